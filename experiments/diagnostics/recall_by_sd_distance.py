"""Which lanes SD + satellite loses against satellite only where the OSM is poor (issue 29): the validation GT lanes
of a world in bands of their mean distance to the nearest SD road (the frame's SD polylines), and per prediction
file the share of each band found within 1 m and 2 m (Fréchet) by one of the frame's k best-scored lanes, k = the
frame's number of GT lanes (a ranking-aware recall: a lane found only by a low-scored prediction does not count).

    python -m experiments.diagnostics.recall_by_sd_distance out/heldout/tune13 --tags sat_s0 both_s0 [--frames 400]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from smartdata.shards.reader import DatasetReader
from smartmodel.evaluation.frechet import frechet_batch
from smartmodel.evaluation.io import load_lane_sets

from .osm_fidelity import _point_to_segments_m, _segments

BANDS_M = ((0.0, 2.0), (2.0, 5.0), (5.0, 8.0), (8.0, np.inf))


def sd_distances(world: Path, frame_ids: set[str]) -> dict[str, list[np.ndarray]]:
    """frame id → the frame's SD segments [S, 2, 2] (ego frame)."""
    out = {}
    for row in DatasetReader(world / "ds").iter_rows(columns=["frame_id", "sd_points"], frame_ids=frame_ids):
        out[row["frame_id"]] = _segments([np.asarray(p, dtype=np.float64) for p in row["sd_points"] if len(p) >= 2])
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m experiments.diagnostics.recall_by_sd_distance", description=__doc__)
    ap.add_argument("world", type=Path, help="OUT/<world> with gt_val.json, ds/ and pred_<tag>.json")
    ap.add_argument("--tags", nargs="+", required=True)
    ap.add_argument("--frames", type=int, default=400, help="the first N validation frames (frame-id order)")
    args = ap.parse_args(argv)
    gt = load_lane_sets(args.world / "gt_val.json", is_gt=True)
    keys = sorted(gt)[: args.frames]
    segs = sd_distances(args.world, set(keys))
    band_of = {}
    for k in keys:
        pts = np.asarray(gt[k].points, dtype=np.float64)
        band_of[k] = np.array([_point_to_segments_m(lane[:, :2], segs[k]).mean() for lane in pts]) if len(pts) else []
    all_d = np.concatenate([d for d in band_of.values() if len(d)])
    share = " ".join(f"{lo:g}-{hi:g} m {((all_d >= lo) & (all_d < hi)).mean():.1%}" for lo, hi in BANDS_M)
    print(f"{args.world.name}: {len(all_d)} GT lanes in {len(keys)} frames; by distance to SD: {share}")
    for tag in args.tags:
        path = args.world / f"pred_{tag}.json"
        if not path.is_file():
            print(f"  {tag}: no {path.name}")
            continue
        pred = load_lane_sets(path, is_gt=False)
        nearest = []  # per GT lane: the Fréchet distance of the nearest of the frame's k best-scored lanes
        for k in keys:
            g = np.asarray(gt[k].points, dtype=np.float64)
            p = pred[k]
            if len(g) == 0:
                continue
            if len(p) == 0:
                nearest.append(np.full(len(g), np.inf))
                continue
            top = np.asarray(p.points, dtype=np.float64)[np.argsort(-p.confidence, kind="stable")[: len(g)]]
            d = frechet_batch(np.repeat(g, len(top), 0), np.tile(top, (len(g), 1, 1))).reshape(len(g), len(top))
            nearest.append(d.min(1))
        best = np.concatenate(nearest)
        cells = []
        for lo, hi in BANDS_M:
            m = (all_d >= lo) & (all_d < hi)
            cells.append(f"{lo:g}-{hi:g} m {(best[m] <= 1).mean():.3f}/{(best[m] <= 2).mean():.3f}")
        print(f"  {tag}: found @1/@2 m  all {(best <= 1).mean():.3f}/{(best <= 2).mean():.3f}  " + "  ".join(cells))


if __name__ == "__main__":
    main()
