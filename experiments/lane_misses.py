"""Where a model's lanes miss DET_l's 1 m threshold: for every GT lane, the best of the frame's 100 best-scored lanes
by Fréchet distance; the share per distance band; for the lanes matched at 1–2 m but not 1 m, whether an end alone
or the interior misses, and how far their ends lie along and across the lane (border ends apart); recall per lane
kind (experiments/junction_recall.py's turning / short / other).

    python experiments/lane_misses.py out/osm11/gt_val.json out/osm11/pred_sat_axis_s1_snap.json
"""

# ruff: noqa: E501, E741, E402
import sys

import numpy as np

from smartmodel.evaluation.frechet import frechet_batch
from smartmodel.evaluation.io import load_lane_sets

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from junction_recall import lane_kinds

gt_path, pred_path = sys.argv[1], sys.argv[2]
gt = load_lane_sets(gt_path, is_gt=True)
pr = load_lane_sets(pred_path, is_gt=False)


def seg_dist(p, poly):
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(((p[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-9)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None] - q, axis=-1).min(1)


rows = []
for k, g in gt.items():
    p = pr.get(k)
    if p is None or len(g.points) == 0 or len(p.points) == 0:
        continue
    G, P = g.points[..., :2].astype(np.float64), p.points[..., :2].astype(np.float64)
    conf = p.confidence
    top = np.argsort(-conf)[:100]
    P = P[top]
    G3, P3 = g.points.astype(np.float64), p.points[top].astype(np.float64)
    d = frechet_batch(np.repeat(G3, len(P3), 0), np.tile(P3, (len(G3), 1, 1))).reshape(len(G), len(P))
    kinds = lane_kinds(g.points)
    for i in range(len(G)):
        j = d[i].argmin()
        dm = d[i, j]
        s = np.linalg.norm(G[i, 0] - P[j, 0])
        e = np.linalg.norm(G[i, -1] - P[j, -1])
        lat = max(seg_dist(P[j, 1:-1], G[i]).max(), seg_dist(G[i, 1:-1], P[j]).max())
        L = np.linalg.norm(np.diff(G[i], axis=0), axis=1).sum()
        rows.append((dm, s, e, lat, kinds[i], L))
r = np.array(rows)
n = len(r)
print(pred_path, "GT lanes", n)
for lo, hi in [(0, 1), (1, 2), (2, 3), (3, 1e9)]:
    m = (r[:, 0] > lo) & (r[:, 0] <= hi)
    print(f" best Fréchet in ({lo},{hi}]: {m.mean():.3f}")
m = (r[:, 0] > 1) & (r[:, 0] <= 2)
x = r[m]
ends_only = (x[:, 3] <= 1) & ((x[:, 1] > 1) | (x[:, 2] > 1))
lat = x[:, 3] > 1
print(
    f"  of (1,2]: ends only {ends_only.mean():.3f} (start>1 {(x[:, 1] > 1).mean():.3f}, end>1 {(x[:, 2] > 1).mean():.3f}); interior>1 {lat.mean():.3f}"
)
print("  median start/end/lat", np.median(x[:, 1:4], 0).round(2))
for kd, name in [(0, "turn"), (1, "short"), (2, "other")]:
    mk = r[:, 4] == kd
    print(
        f"  {name}: share {mk.mean():.3f}  recall@1 {(r[mk, 0] <= 1).mean():.3f} @2 {(r[mk, 0] <= 2).mean():.3f}, median length {np.median(r[mk, 5]):.1f}"
    )
# end decomposition for the (1,2] bucket
from smartdata.geometry.region import DEFAULT_REGION as R

rows2 = []
for k, g in gt.items():
    p = pr.get(k)
    if p is None or len(g.points) == 0 or len(p.points) == 0:
        continue
    G3 = g.points.astype(np.float64)
    top = np.argsort(-p.confidence)[:100]
    P3 = p.points[top].astype(np.float64)
    d = frechet_batch(np.repeat(G3, len(P3), 0), np.tile(P3, (len(G3), 1, 1))).reshape(len(G3), len(P3))
    for i in range(len(G3)):
        j = d[i].argmin()
        if not (1 < d[i, j] <= 2):
            continue
        for e, (gi, gn) in enumerate([(0, 1), (-1, -2)]):
            ge = G3[i, gi, :2]
            t = G3[i, gi, :2] - G3[i, gn, :2]
            t /= np.linalg.norm(t) + 1e-9
            err = P3[j, gi, :2] - ge
            lon = err @ t
            lat = abs(err[0] * t[1] - err[1] * t[0])
            border = min(R.x_max_m - abs(ge[0]), R.y_max_m - abs(ge[1])) < 0.3
            rows2.append((border, lon, lat, np.linalg.norm(err)))
x = np.array(rows2)
for b in (1, 0):
    m = x[:, 0] == b
    y = x[m]
    print(
        f"  ends {'at border' if b else 'inside'}: n {m.sum()}  |err|>1 {(y[:, 3] > 1).mean():.2f}  median lon {np.median(y[:, 1]):+.2f} (|lon| {np.median(abs(y[:, 1])):.2f})  lat {np.median(y[:, 2]):.2f}"
    )
