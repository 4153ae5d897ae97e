"""Where a model's lanes miss DET_l's 1 m threshold: for every GT lane, the best of the frame's 100 best-scored lanes
by Fréchet distance; the share per distance band; for the lanes matched at 1–2 m but not 1 m, whether an end alone
or the interior misses, and how far their ends lie along and across the lane (border ends apart); recall per lane
kind (junction_recall's turning / short / other).

    python -m experiments.diagnostics.lane_misses out/heldout/tune11/gt_val.json out/heldout/tune11/pred_sat_s0.json
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from smartdata.geometry.region import DEFAULT_REGION
from smartmodel.evaluation.frechet import frechet_batch
from smartmodel.evaluation.io import load_lane_sets

from .junction_recall import lane_kinds

TOP_LANES = 100  # the best-scored lanes of a frame searched for each GT lane
BORDER_M = 0.3  # a GT end this close to the crop's border is a border end


def seg_dist(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """[N] distance of each point [N, 2] to the polyline [M, 2]."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(((points[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-9)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - q, axis=-1).min(1)


def best_matches(gt: dict, pred: dict):
    """Per GT lane of every frame: (GT points [P, 3], the nearest top-scored prediction [P, 3], their Fréchet m)."""
    for key, g in gt.items():
        p = pred.get(key)
        if p is None or len(g.points) == 0 or len(p.points) == 0:
            continue
        gt_points = g.points.astype(np.float64)
        top = p.points[np.argsort(-p.confidence)[:TOP_LANES]].astype(np.float64)
        d = frechet_batch(np.repeat(gt_points, len(top), 0), np.tile(top, (len(gt_points), 1, 1)))
        d = d.reshape(len(gt_points), len(top))
        kinds = lane_kinds(g.points)
        for i in range(len(gt_points)):
            j = d[i].argmin()
            yield gt_points[i], top[j], d[i, j], kinds[i]


def lane_rows(matches) -> np.ndarray:
    """[N, 6]: Fréchet m, start error m, end error m, interior error m, lane kind, GT length m."""
    rows = []
    for g3, p3, d, kind in matches:
        g, p = g3[:, :2], p3[:, :2]
        interior = max(seg_dist(p[1:-1], g).max(), seg_dist(g[1:-1], p).max())
        length_m = np.linalg.norm(np.diff(g, axis=0), axis=1).sum()
        rows.append((d, np.linalg.norm(g[0] - p[0]), np.linalg.norm(g[-1] - p[-1]), interior, kind, length_m))
    return np.array(rows)


def end_rows(matches) -> np.ndarray:
    """[N, 4] for both ends of every lane matched at 1–2 m: at the border, along-lane, across-lane, total error m."""
    rows = []
    for g3, p3, d, _ in matches:
        if not 1 < d <= 2:
            continue
        for end, inner in ((0, 1), (-1, -2)):
            e = g3[end, :2]
            t = e - g3[inner, :2]
            t /= np.linalg.norm(t) + 1e-9
            err = p3[end, :2] - e
            across = abs(err[0] * t[1] - err[1] * t[0])
            border = min(DEFAULT_REGION.x_max_m - abs(e[0]), DEFAULT_REGION.y_max_m - abs(e[1])) < BORDER_M
            rows.append((border, err @ t, across, np.linalg.norm(err)))
    return np.array(rows).reshape(-1, 4)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gt", type=Path)
    ap.add_argument("pred", type=Path)
    args = ap.parse_args(argv)
    gt = load_lane_sets(args.gt, is_gt=True)
    pred = load_lane_sets(args.pred, is_gt=False)
    matches = list(best_matches(gt, pred))
    r = lane_rows(matches)
    print(args.pred, "GT lanes", len(r))
    for lo, hi in [(0, 1), (1, 2), (2, 3), (3, 1e9)]:
        print(f" best Fréchet in ({lo},{hi}]: {((r[:, 0] > lo) & (r[:, 0] <= hi)).mean():.3f}")
    x = r[(r[:, 0] > 1) & (r[:, 0] <= 2)]
    if len(x):
        ends_only = (x[:, 3] <= 1) & ((x[:, 1] > 1) | (x[:, 2] > 1))
        print(
            f"  of (1,2]: ends only {ends_only.mean():.3f} (start>1 {(x[:, 1] > 1).mean():.3f}, "
            f"end>1 {(x[:, 2] > 1).mean():.3f}); interior>1 {(x[:, 3] > 1).mean():.3f}"
        )
        print("  median start/end/lat", np.median(x[:, 1:4], 0).round(2))
    for kind, name in [(0, "turn"), (1, "short"), (2, "other")]:
        k = r[:, 4] == kind
        print(
            f"  {name}: share {k.mean():.3f}  recall@1 {(r[k, 0] <= 1).mean():.3f} @2 {(r[k, 0] <= 2).mean():.3f}, "
            f"median length {np.median(r[k, 5]):.1f}"
        )
    e = end_rows(matches)
    for border in (1, 0):
        y = e[e[:, 0] == border]
        if not len(y):
            continue
        print(
            f"  ends {'at border' if border else 'inside'}: n {len(y)}  |err|>1 {(y[:, 3] > 1).mean():.2f}  "
            f"median lon {np.median(y[:, 1]):+.2f} (|lon| {np.median(abs(y[:, 1])):.2f})  lat {np.median(y[:, 2]):.2f}"
        )


if __name__ == "__main__":
    main()
