"""DET_l: 11-point interpolated average precision of lane centerlines, per threshold, pooled over frames.

Predictions of all frames are ranked by decreasing confidence (stable: frame order, then list order).
In float32: TP_k, FP_k cumulative counts; recall_k = TP_k / max(N_gt, ε), precision_k = TP_k / max(TP_k +
FP_k, ε). AP = (1/11) Σ_q max{precision_k : recall_k ≥ fl32(ρ_q)}, ρ_q = 0, 0.1, …, 1.0, summed in float32.
Special cases: no GT and no predictions → 1; otherwise no predictions or no GT → 0.
DET_l is the float32 mean of AP at 1, 2 and 3 m.
"""

from __future__ import annotations

import numpy as np

EPS32 = np.finfo(np.float32).eps
RECALL_GRID = np.arange(0.0, 1.1, 0.1)  # the devkit's double grid; compared after rounding to float32


def average_precision(confidence: np.ndarray, is_tp: np.ndarray, num_gt: int) -> np.float32:
    if num_gt == 0 and len(confidence) == 0:
        return np.float32(1.0)
    if len(confidence) == 0:
        return np.float32(0.0)
    order = np.argsort(-np.asarray(confidence, dtype=np.float64), kind="stable")
    tp = np.asarray(is_tp, dtype=bool)[order]
    tp_cum = np.cumsum(tp.astype(np.float32), dtype=np.float32)
    fp_cum = np.cumsum((~tp).astype(np.float32), dtype=np.float32)
    recall = (tp_cum / np.maximum(np.float32(num_gt), EPS32)).astype(np.float32)
    precision = (tp_cum / np.maximum(tp_cum + fp_cum, EPS32)).astype(np.float32)
    total = np.float32(0.0)
    for rho in RECALL_GRID.astype(np.float32):
        reached = precision[recall >= rho]
        total = np.float32(total + (reached.max() if len(reached) else np.float32(0.0)))
    return np.float32(total / np.float32(11.0))


def mean_float32(values: list[np.float32]) -> np.float32:
    total = np.float32(0.0)
    for v in values:
        total = np.float32(total + np.float32(v))
    return np.float32(total / np.float32(len(values)))
