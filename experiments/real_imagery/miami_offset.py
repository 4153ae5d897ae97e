"""How far the real tiles under the Miami scenario sit from its AV2 HD map (issue 35, experiment 1).

Research-only data (``../shared/data/imagery/research_only/laneextraction/``) is read in place; nothing is written
into the project but numbers on stdout (and, with ``--png``, pictures under ``out/``).

Three estimates of the offset o (the imagery shows AV2 map point p at p + o; city frame = UTM 17N grid, metres):

1. **lanes vs lanes** (vector only): the tile's hand-drawn lanes against the AV2 centrelines of
   ``log_map_archive_bc231742…json``; translation-only ICP of AV2 centreline points (every 0.5 m) onto the
   GeoJSON lanes (nearest segment of a lane whose direction is within 30°, pairs beyond 3 m left out), medians.
2. **imagery vs the tile's own lanes**: the project's marking-correlation estimator (``smartdata.registration``)
   on frames driven along the tile's lane graph over the tile's image (as ``smart sat register --source --hdmap``).
3. **imagery vs AV2 GT** on the dataset's own frames (``out/real_imagery/miami_real``): the estimator with a
   wider search (±5 m). One drive in one heading: the offset along the road is weakly determined.

1 + 2 composes to the offset of the imagery against the AV2 map, to compare with 3.

    .venv/bin/python experiments/real_imagery/miami_offset.py [--tile 33] [--dataset out/real_imagery/miami_real]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
LANEX = ROOT.parent / "shared/data/imagery/research_only/laneextraction"
SCENARIO = "bc231742-c583-41ac-b823-0876ffee05c6"
AV2_MAP = ROOT / f"data/samples/av2_sdplusplus/{SCENARIO}/log_map_archive_{SCENARIO}.json"


def _resample(xy: np.ndarray, step_m: float) -> np.ndarray:
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < step_m:
        return xy[:1]
    t = np.arange(0.0, s[-1], step_m)
    return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)


def av2_centrelines_city() -> list[np.ndarray]:
    from smartdata.av2.hd_map import HDMap

    m = HDMap.from_json_file(AV2_MAP)
    return [ls.centerline()[:, :2] for ls in m.lane_segments.values()]


def geojson_lanes_city(tile: int) -> list[np.ndarray]:
    from smartdata.geo.georef import CityGeoref

    geo = CityGeoref.for_city("MIA")
    fc = json.loads((LANEX / f"sat_{tile}_lanes.geojson").read_text())
    out = []
    for f in fc["features"]:
        c = np.asarray(f["geometry"]["coordinates"], dtype=np.float64)[:, :2]
        x, y = geo.wgs84_to_city(c[:, 1], c[:, 0])
        out.append(np.stack([x, y], axis=1))
    return out


def lanes_vs_lanes(av2: list[np.ndarray], gj: list[np.ndarray], iters: int = 10) -> dict:
    """Median translation that moves the AV2 centrelines onto the GeoJSON lanes (direction-matched)."""
    lines = [s for s in gj if len(s) >= 2]
    segs_a = np.concatenate([s[:-1] for s in lines])
    segs_b = np.concatenate([s[1:] for s in lines])
    d = segs_b - segs_a
    seg_len = np.hypot(d[:, 0], d[:, 1])
    keep = seg_len > 1e-3
    segs_a, d, seg_len = segs_a[keep], d[keep], seg_len[keep]
    seg_dir = d / seg_len[:, None]
    pts, dirs = [], []
    for c in av2:
        r = _resample(c, 0.5)
        if len(r) < 3:
            continue
        t = np.gradient(r, axis=0)
        t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-9)[:, None]
        pts.append(r)
        dirs.append(t)
    p, td = np.concatenate(pts), np.concatenate(dirs)
    lo, hi = segs_a.min(axis=0) - 5, segs_a.max(axis=0) + 5
    inside = np.all((p > lo) & (p < hi), axis=1)
    p, td = p[inside], td[inside]
    o = np.zeros(2)
    for _ in range(iters):
        q = p + o
        resid = []
        for i in range(0, len(q), 2000):
            qq = q[i : i + 2000]
            rel = qq[:, None, :] - segs_a[None]
            u = np.clip(np.einsum("nmk,mk->nm", rel, seg_dir), 0, seg_len[None])
            foot = segs_a[None] + u[..., None] * seg_dir[None]
            dist = np.hypot(*(qq[:, None, :] - foot).transpose(2, 0, 1))
            cosang = td[i : i + 2000] @ seg_dir.T
            dist = np.where(cosang > np.cos(np.radians(30)), dist, np.inf)
            j = np.argmin(dist, axis=1)
            dj = dist[np.arange(len(qq)), j]
            r = foot[np.arange(len(qq)), j] - qq
            resid.append(np.where((dj < 3.0)[:, None], r, np.nan))
        r = np.concatenate(resid)
        good = ~np.isnan(r[:, 0])
        step = np.median(r[good], axis=0)
        o = o + step
        if np.hypot(*step) < 1e-3:
            break
    dist_after = np.hypot(r[good, 0] - step[0], r[good, 1] - step[1])
    return {
        "east_m": float(o[0]),
        "north_m": float(o[1]),
        "points": int(good.sum()),
        "of_points": int(len(p)),
        "median_residual_m": float(np.median(dist_after)),
        "p90_residual_m": float(np.quantile(dist_after, 0.9)),
    }


def imagery_vs_own_lanes(tile: int, frames: int) -> dict:
    from smartdata.registration.estimator import estimate_areas
    from smartdata.registration.hdmap_frames import rows_over_hd_map

    with tempfile.TemporaryDirectory() as cache:
        rows = rows_over_hd_map(
            str(LANEX / f"sat_{tile}.jpg"), LANEX / f"sat_{tile}_lanes.geojson", frames, Path(cache)
        )
    (a,) = estimate_areas(rows)
    return {k: getattr(a, k) for k in ("east_m", "north_m", "n_frames", "peak_sharpness", "halves_m", "reason")}


def imagery_vs_av2(dataset: Path, max_offset_m: float) -> dict:
    from smartdata.registration.dataset_register import area_rows
    from smartdata.registration.estimator import EstimatorSettings, estimate_areas

    rows = list(area_rows(dataset, None, 10_000))
    out = {}
    for a in estimate_areas(rows, EstimatorSettings(max_offset_m=max_offset_m, min_sharpness=0.0, max_halves_m=99)):
        out[a.sat_source] = {
            k: getattr(a, k) for k in ("east_m", "north_m", "n_frames", "peak_sharpness", "halves_m", "reason")
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tile", type=int, nargs="+", default=[33, 31])
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--dataset", type=Path, default=ROOT / "out/real_imagery/miami_real")
    ap.add_argument("--max-offset-m", type=float, default=5.0)
    args = ap.parse_args()
    av2 = av2_centrelines_city()
    for tile in args.tile:
        vv = lanes_vs_lanes(av2, geojson_lanes_city(tile))
        print(f"tile {tile}: GeoJSON lanes vs AV2 centrelines (GeoJSON shows AV2 p at p + o): {json.dumps(vv)}")
        iv = imagery_vs_own_lanes(tile, args.frames)
        print(f"tile {tile}: imagery vs its own lanes (imagery shows lane p at p + o): {json.dumps(iv)}")
        if iv["east_m"] is not None:
            e, n = vv["east_m"] + iv["east_m"], vv["north_m"] + iv["north_m"]
            print(f"tile {tile}: composed imagery vs AV2: east {e:+.2f} m, north {n:+.2f} m")
    if args.dataset.exists():
        est = imagery_vs_av2(args.dataset, args.max_offset_m)
        print(f"dataset frames, imagery vs AV2 GT (±{args.max_offset_m:g} m): {json.dumps(est)}")


if __name__ == "__main__":
    main()
