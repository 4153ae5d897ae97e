"""How a model's DET_l splits into finding lanes and ranking them, comparable across worlds of different lane counts:
per world, predictions per GT lane, the recall over all predictions, and the precision of the top-scored N/2 and N
predictions (N the world's GT lane count; all val frames pooled, by descending score, as DET_l's AP ranks them),
at 1 m and 3 m.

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


def ranking_figures(gt_path: Path, pred_path: Path) -> str:
    gt = load_lane_sets(gt_path, is_gt=True)
    pred = load_lane_sets(pred_path, is_gt=False)
    keys = list(gt)
    n_gt = sum(len(gt[k]) for k in keys)
    result = evaluate(gt, pred, thresholds_m=(1.0, 3.0))  # matches in the order of gt's frames
    conf = np.concatenate([pred[k].confidence for k in keys])
    order = np.argsort(-conf, kind="stable")
    cells = [f"{n_gt} | {len(conf) / max(n_gt, 1):.1f}"]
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
    return " | ".join(cells)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the runner's worlds folder (e.g. out/heldout)")
    ap.add_argument("run", help="ROW_sSEED, as in pred_<ROW_sSEED>.json")
    ap.add_argument("worlds", nargs="+")
    args = ap.parse_args()
    print(
        "| world | GT lanes | predictions / GT lane | AP@1 m | recall@1 m | P@N/2 1 m | P@N 1 m "
        "| AP@3 m | recall@3 m | P@N/2 3 m | P@N 3 m |"
    )
    print("| --- " * 11 + "|")
    for world in args.worlds:
        folder = args.out / world
        print(f"| {world} | {ranking_figures(folder / 'gt_val.json', folder / f'pred_{args.run}.json')} |", flush=True)


if __name__ == "__main__":
    main()
