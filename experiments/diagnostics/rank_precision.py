"""Where a model's DET_l ranking goes wrong: precision at 1 m and 3 m of its predictions in bands of rank (all val
frames pooled, by descending score, as DET_l's AP ranks them), and the share of each band that lies on an SD-heuristic
lane (mean point distance under 1 m to one of the SD heuristic's lanes of the frame), with the precision of
those and of the others. An SD + satellite model whose SD-seeded queries keep the heuristic's geometry shows a high
"on SD" share at the top ranks.

    python -m experiments.diagnostics.rank_precision out/heldout/tune11/gt_val.json \
        out/heldout/tune11/pred_both_s0.json out/heldout/tune11/pred_sd_heuristic.json
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.io import load_lane_sets

BANDS = [(0, 500), (500, 1000), (1000, 2000), (2000, 4000), (4000, 8000), (8000, 16000)]
ON_SD_M = 1.0


def on_sd(pred_points: np.ndarray, sd_points: np.ndarray) -> np.ndarray:
    """``[N, P, 2]``, ``[M, P, 2]`` → for each prediction, whether an SD lane lies within ``ON_SD_M`` (mean)."""
    if not len(sd_points) or not len(pred_points):
        return np.zeros(len(pred_points), dtype=bool)
    mean_m = np.linalg.norm(pred_points[:, None] - sd_points[None], axis=-1).mean(-1)
    return mean_m.min(1) < ON_SD_M


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gt", type=Path)
    ap.add_argument("pred", type=Path)
    ap.add_argument("sd_baseline", type=Path)
    args = ap.parse_args()
    gt = load_lane_sets(args.gt, is_gt=True)
    pred = load_lane_sets(args.pred, is_gt=False)
    sd = load_lane_sets(args.sd_baseline, is_gt=False)
    keys = list(gt)
    result = evaluate(gt, pred, thresholds_m=(1.0, 3.0))  # matches in the order of gt's frames
    conf = np.concatenate([pred[k].confidence for k in keys])
    lanes = [np.asarray(pred[k].points, np.float32).reshape(-1, 11, 3)[..., :2] for k in keys]
    sd_lanes = [np.asarray(sd[k].points, np.float32).reshape(-1, 11, 3)[..., :2] for k in keys]
    near = np.concatenate([on_sd(p, q) for p, q in zip(lanes, sd_lanes)])
    order = np.argsort(-conf, kind="stable")
    print(f"{args.pred}: {len(conf)} predictions")
    print("| threshold | AP | rank | precision | on SD | precision on SD / off SD | lowest score |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for key in ("1.0", "3.0"):
        tp = np.concatenate([np.array([m is not None for m in frame], dtype=bool) for frame in result.matches[key]])
        for lo, hi in BANDS:
            band = order[lo:hi]
            if not len(band):
                break
            t, n = tp[band], near[band]
            on = f"{t[n].mean():.3f}" if n.any() else "—"
            off = f"{t[~n].mean():.3f}" if (~n).any() else "—"
            print(
                f"| {key} m | {result.DET_l_per_threshold[key]:.3f} | {lo}–{hi} | {t.mean():.3f} | {n.mean():.2f} "
                f"| {on} / {off} | {conf[band].min():.2f} |"
            )


if __name__ == "__main__":
    main()
