"""Duplicate lanes in written predictions, and what dropping them would give (issue 29: SD + satellite below
satellite only where the OSM is poor).

A model that seeds its queries with SD proposals and traced satellite proposals can return two lanes for one road
lane; under DET_l the second is a false positive at a high score. For each prediction file OUT/<world>/pred_<tag>.json
and each threshold T (metres), lanes are visited by descending score and a lane is dropped when its mean point distance
(the 11 points in order) to a kept lane is below T (its row and column leave the topology); then DET_l, AP@1 m and
TOP_ll against OUT/<world>/gt_val.json. T = 0 is the file as written. Prints one line per world, tag and threshold,
and the share of lanes within 1 m of a better one.

    python -m experiments.diagnostics.lane_nms_offline out/heldout --tags both_s0 sat_s0 --worlds tune11 tune13 \
        [--thresholds 0 0.5 1 1.5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.evaluation.io import load_lane_sets


def mean_point_distance_m(points: np.ndarray) -> np.ndarray:
    """[N, N] mean distance of the lanes' points, index by index (x, y only)."""
    xy = points[:, :, :2]
    return np.linalg.norm(xy[:, None] - xy[None, :], axis=-1).mean(axis=-1)


def kept_lanes(points: np.ndarray, scores: np.ndarray, threshold_m: float) -> np.ndarray:
    """Indices of the lanes kept, by descending score, when those within ``threshold_m`` of a kept lane drop."""
    order = np.argsort(-scores, kind="stable")
    if threshold_m <= 0 or len(order) < 2:
        return order
    dist = mean_point_distance_m(points)
    kept: list[int] = []
    for i in order:
        if not kept or dist[i, kept].min() >= threshold_m:
            kept.append(int(i))
    return np.asarray(kept, dtype=np.int64)


def suppressed(pred: dict[str, LaneSet], threshold_m: float) -> dict[str, LaneSet]:
    out = {}
    for fid, lanes in pred.items():
        points = np.asarray(lanes.points, dtype=np.float32).reshape(len(lanes), -1, 3)
        scores = np.asarray(lanes.confidence, dtype=np.float64)
        keep = kept_lanes(points, scores, threshold_m)
        topology = np.asarray(lanes.topology_lclc, dtype=np.float64).reshape(len(scores), len(scores))
        out[fid] = LaneSet.from_arrays(fid, points[keep], topology[np.ix_(keep, keep)], scores[keep])
    return out


def duplicate_share(pred: dict[str, LaneSet], within_m: float = 1.0) -> float:
    """The share of predicted lanes within ``within_m`` of a lane with a higher score."""
    dup = total = 0
    for lanes in pred.values():
        n = len(lanes)
        if n < 2:
            total += n
            continue
        points = np.asarray(lanes.points, dtype=np.float32).reshape(n, -1, 3)
        scores = np.asarray(lanes.confidence, dtype=np.float64)
        dist = mean_point_distance_m(points)
        better = scores[None, :] > scores[:, None]  # [i, j]: lane j scores above lane i
        dup += int(((dist < within_m) & better).any(axis=1).sum())
        total += n
    return dup / max(total, 1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m experiments.diagnostics.lane_nms_offline", description=__doc__)
    ap.add_argument("out", type=Path)
    ap.add_argument("--tags", nargs="+", required=True, help="prediction tags: pred_<tag>.json")
    ap.add_argument("--worlds", nargs="+", required=True)
    ap.add_argument("--thresholds", nargs="+", type=float, default=[0.0, 0.5, 1.0, 1.5])
    args = ap.parse_args(argv)
    for world in args.worlds:
        gt = load_lane_sets(args.out / world / "gt_val.json", is_gt=True)
        for tag in args.tags:
            pred = load_lane_sets(args.out / world / f"pred_{tag}.json", is_gt=False)
            lanes = sum(len(p) for p in pred.values()) / max(len(pred), 1)
            share = duplicate_share(pred)
            for t in args.thresholds:
                r = evaluate(gt, suppressed(pred, t))
                ap1 = r.DET_l_per_threshold["1.0"]
                print(
                    f"{world} {tag} nms {t:g} m: DET_l {r.DET_l:.4f}  TOP_ll {r.TOP_ll:.4f}  AP@1 m {ap1:.3f}"
                    f"  ({lanes:.1f} lanes a frame, {share:.1%} within 1 m of a better one)",
                    flush=True,
                )


if __name__ == "__main__":
    main()
