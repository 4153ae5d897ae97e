"""How a model's DET_l splits into finding lanes and ranking them, comparable across worlds of different lane counts:
per world, predictions per GT lane, the recall over all predictions, and the precision of the top-scored N/2 and N
predictions (N the world's GT lane count; all val frames pooled, by descending score, as DET_l's AP ranks them),
at 1 m and 3 m. Then, of the N/2 top-scored predictions that match no GT lane at 3 m, the share that lies on the
road (every point within 1.5 m of a GT lane point) and the share of those reversed (closer to a GT lane walked
backwards, by more than 0.5 m of mean point distance); and DET_l of the frames with few, some and many GT lanes
(LANE_BANDS), each band evaluated alone.

    python -m experiments.diagnostics.precision_at_gt_count out/heldout ROW_SEED tune11 test101 ...

reads OUT/<world>/gt_val.json and OUT/<world>/pred_<ROW_SEED>.json (e.g. ``sat_s0``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.evaluation.io import load_lane_sets

THRESHOLDS_M = ("1.0", "3.0")
ON_ROAD_M = 1.5
REVERSED_MARGIN_M = 0.5
LANE_BANDS = ((0, 12), (13, 20), (21, 10_000))  # GT lanes a frame


@dataclass(frozen=True)
class ThresholdFigures:
    ap: float
    recall: float  # GT lanes matched by any prediction / GT lanes
    precision_half_n: float  # of the N/2 best-scored predictions
    precision_n: float  # of the N best-scored


@dataclass(frozen=True)
class RankingFigures:
    gt_lanes: int
    predictions_per_gt_lane: float
    by_threshold: dict[str, ThresholdFigures]  # "1.0", "3.0"
    misses_on_road: float  # share of the N/2 best-scored that miss at 3 m lying on the road
    on_road_reversed: float  # share of those on-road misses that run backwards
    det_by_lane_band: tuple[tuple[float, int], ...]  # (DET_l, frames) per LANE_BANDS band


def lane_points_xy(lane_set: LaneSet) -> np.ndarray:
    return np.asarray(lane_set.points, np.float32).reshape(len(lane_set), -1, 3)[..., :2]


def false_positive_kinds(gt: dict, pred: dict, keys: list[str], matches_3m: list, in_top: np.ndarray) -> tuple:
    """Of the unmatched predictions flagged in ``in_top`` (flat, in the frames' order): on the road, reversed."""
    on_road = reversed_ = total = 0
    offset = 0
    for fi, key in enumerate(keys):
        g, p = lane_points_xy(gt[key]), lane_points_xy(pred[key])
        for pi, match in enumerate(matches_3m[fi]):
            if match is not None or not in_top[offset + pi]:
                continue
            total += 1
            if not len(g):
                continue
            nearest_m = np.linalg.norm(p[pi][:, None, None] - g[None], axis=-1).min(axis=(1, 2))
            if nearest_m.max() >= ON_ROAD_M:
                continue
            on_road += 1
            forward_m = np.linalg.norm(p[pi][None] - g, axis=-1).mean(-1).min()
            backward_m = np.linalg.norm(p[pi][None, ::-1] - g, axis=-1).mean(-1).min()
            reversed_ += backward_m + REVERSED_MARGIN_M < forward_m
        offset += len(p)
    return on_road / max(total, 1), reversed_ / max(on_road, 1)


def det_of_frames(gt: dict, pred: dict, keys: list[str]) -> tuple[float, int]:
    """(DET_l, frames) of the frames ``keys`` evaluated alone (nan for none)."""
    return (evaluate({k: gt[k] for k in keys}, {k: pred[k] for k in keys}).DET_l if keys else float("nan")), len(keys)


def top_ranked(confidence: np.ndarray, n: int) -> np.ndarray:
    """Flat mask of the ``n`` best-scored predictions (ties in the frames' order), as DET_l's AP ranks them."""
    mask = np.zeros(len(confidence), dtype=bool)
    mask[np.argsort(-confidence, kind="stable")[:n]] = True
    return mask


def det_by_lane_band(gt: dict, pred: dict) -> tuple[tuple[float, int], ...]:
    return tuple(det_of_frames(gt, pred, [k for k in gt if lo <= len(gt[k]) <= hi]) for lo, hi in LANE_BANDS)


def ranking_figures(gt_path: Path, pred_path: Path) -> RankingFigures:
    gt = load_lane_sets(gt_path, is_gt=True)
    pred = load_lane_sets(pred_path, is_gt=False)
    keys = list(gt)
    n_gt = sum(len(gt[k]) for k in keys)
    result = evaluate(gt, pred, thresholds_m=(1.0, 3.0))  # matches in the order of gt's frames
    conf = np.concatenate([pred[k].confidence for k in keys])
    order = np.argsort(-conf, kind="stable")
    by_threshold = {}
    for key in THRESHOLDS_M:
        tp = np.concatenate([np.array([m is not None for m in frame], dtype=bool) for frame in result.matches[key]])
        hits = np.cumsum(tp[order])

        def precision(n: int) -> float:
            n = min(n, len(hits))
            return float(hits[n - 1] / n) if n else float("nan")

        recall = float(hits[-1] / n_gt) if len(hits) and n_gt else 0.0
        by_threshold[key] = ThresholdFigures(
            result.DET_l_per_threshold[key], recall, precision(n_gt // 2), precision(n_gt)
        )
    in_top = top_ranked(conf, n_gt // 2)
    on_road, reversed_ = false_positive_kinds(gt, pred, keys, result.matches["3.0"], in_top)
    return RankingFigures(n_gt, len(conf) / max(n_gt, 1), by_threshold, on_road, reversed_, det_by_lane_band(gt, pred))


def table_row(world: str, f: RankingFigures) -> str:
    cells = [world, str(f.gt_lanes), f"{f.predictions_per_gt_lane:.1f}"]
    for t in f.by_threshold.values():
        cells += [f"{t.ap:.3f}", f"{t.recall:.3f}", f"{t.precision_half_n:.3f}", f"{t.precision_n:.3f}"]
    cells += [f"{f.misses_on_road:.2f}", f"{f.on_road_reversed:.2f}"]
    cells += [f"{det:.3f} ({frames})" for det, frames in f.det_by_lane_band]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the runner's worlds folder (e.g. out/heldout)")
    ap.add_argument("run", help="ROW_sSEED, as in pred_<ROW_sSEED>.json")
    ap.add_argument("worlds", nargs="+")
    args = ap.parse_args()
    print(
        "| world | GT lanes | predictions / GT lane | AP@1 m | recall@1 m | P@N/2 1 m | P@N 1 m "
        "| AP@3 m | recall@3 m | P@N/2 3 m | P@N 3 m | top-N/2 misses on the road | of those reversed "
        "| DET_l ≤ 12 lanes (frames) | 13–20 | > 20 |"
    )
    print("| --- " * 16 + "|")
    for world in args.worlds:
        folder = args.out / world
        print(table_row(world, ranking_figures(folder / "gt_val.json", folder / f"pred_{args.run}.json")), flush=True)


if __name__ == "__main__":
    main()
