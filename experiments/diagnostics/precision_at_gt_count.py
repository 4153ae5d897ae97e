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
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.io import load_lane_sets

THRESHOLDS_M = ("1.0", "3.0")
ON_ROAD_M = 1.5
REVERSED_MARGIN_M = 0.5
LANE_BANDS = ((0, 12), (13, 20), (21, 10_000))  # GT lanes a frame


def lane_points_xy(lane_set) -> np.ndarray:
    return np.asarray(lane_set.points, np.float32).reshape(len(lane_set), -1, 3)[..., :2]


def false_positive_kinds(gt: dict, pred: dict, keys: list[str], matches_3m: list, top: set) -> tuple[float, float]:
    """Of the top-ranked unmatched predictions (``top``: (frame index, prediction index)): on the road, reversed."""
    on_road = reversed_ = total = 0
    for fi, key in enumerate(keys):
        g, p = lane_points_xy(gt[key]), lane_points_xy(pred[key])
        for pi, match in enumerate(matches_3m[fi]):
            if match is not None or (fi, pi) not in top:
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
    return on_road / max(total, 1), reversed_ / max(on_road, 1)


def det_by_lane_band(gt: dict, pred: dict) -> str:
    cells = []
    for lo, hi in LANE_BANDS:
        keys = [k for k in gt if lo <= len(gt[k]) <= hi]
        det = evaluate({k: gt[k] for k in keys}, {k: pred[k] for k in keys}).DET_l if keys else float("nan")
        cells.append(f"{det:.3f} ({len(keys)})")
    return " | ".join(cells)


def ranking_figures(gt_path: Path, pred_path: Path) -> str:
    gt = load_lane_sets(gt_path, is_gt=True)
    pred = load_lane_sets(pred_path, is_gt=False)
    keys = list(gt)
    n_gt = sum(len(gt[k]) for k in keys)
    result = evaluate(gt, pred, thresholds_m=(1.0, 3.0))  # matches in the order of gt's frames
    conf = np.concatenate([pred[k].confidence for k in keys])
    order = np.argsort(-conf, kind="stable")
    cells = [f"{n_gt} | {len(conf) / max(n_gt, 1):.1f}"]
    frame_of = np.concatenate([np.full(len(pred[k]), i) for i, k in enumerate(keys)])
    index_in_frame = np.concatenate([np.arange(len(pred[k])) for k in keys])
    for key in THRESHOLDS_M:
        tp = np.concatenate([np.array([m is not None for m in frame], dtype=bool) for frame in result.matches[key]])
        hits = np.cumsum(tp[order])

        def precision(n: int) -> str:
            n = min(n, len(hits))
            return f"{hits[n - 1] / n:.3f}" if n else "—"

        recall = hits[-1] / n_gt if len(hits) and n_gt else 0.0
        cells.append(
            f"{result.DET_l_per_threshold[key]:.3f} | {recall:.3f} | {precision(n_gt // 2)} | {precision(n_gt)}"
        )
    top = {(int(frame_of[i]), int(index_in_frame[i])) for i in order[: n_gt // 2]}
    on_road, reversed_ = false_positive_kinds(gt, pred, keys, result.matches["3.0"], top)
    cells.append(f"{on_road:.2f} | {reversed_:.2f} | {det_by_lane_band(gt, pred)}")
    return " | ".join(cells)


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
        print(f"| {world} | {ranking_figures(folder / 'gt_val.json', folder / f'pred_{args.run}.json')} |", flush=True)


if __name__ == "__main__":
    main()
