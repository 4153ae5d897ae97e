"""TOP_ll (v2.1): per-vertex topology AP over the GT lane graph of each frame.

For a frame with N ≥ 1 GT lanes at threshold τ, with m(i) the prediction matched to GT lane i:
S[i, j] = T[m(i), m(j)] when both are matched, else (1 − A[i, j]) · (0.5 + 2⁻²³) (a non-edge becomes a
false edge just above the cut, a GT edge a missed one). For every vertex v, once over its row
(successors) and once over its column (predecessors): predicted = {u : S > 0.5} ranked by decreasing
score (stable), true = {u : A = 1}; both empty → 1, one empty → 0, else
AP(v) = (1/|true|) Σ_{k: k-th ranked ∈ true} precision@k (precision float32).
TOP_ll = mean of all 2N vertex APs over frames and thresholds.
"""

from __future__ import annotations

import numpy as np

FILL_SCORE = 0.5 + 2.0**-23


def score_matrix(gt_adj: np.ndarray, pred_scores: np.ndarray, matched_pred_of_gt: np.ndarray) -> np.ndarray:
    """``[N, N]`` float64 S over GT indices; ``matched_pred_of_gt[i]`` is m(i) or −1."""
    a = gt_adj.astype(np.float64)
    s = (1.0 - a) * FILL_SCORE
    ok = np.nonzero(matched_pred_of_gt >= 0)[0]
    if len(ok):
        m = matched_pred_of_gt[ok]
        s[np.ix_(ok, ok)] = pred_scores[np.ix_(m, m)]
    return s


def vertex_ap_rows(scores: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """AP of every row of ``scores`` against the 0/1 rows of ``truth`` → ``[N]`` float64."""
    n = scores.shape[1]
    predicted = scores > 0.5
    n_true = truth.sum(axis=1)
    n_pred = predicted.sum(axis=1)
    order = np.argsort(-scores, axis=1, kind="stable")
    hits = (np.take_along_axis(truth, order, axis=1) > 0) & np.take_along_axis(predicted, order, axis=1)
    cum = np.cumsum(hits, axis=1).astype(np.float32)
    ranks = np.arange(1, n + 1, dtype=np.float32)
    precision = (cum / ranks).astype(np.float32)
    sums = np.einsum("ij,ij->i", precision, hits.astype(np.float32)).astype(np.float32)
    ap = np.where(n_true > 0, sums.astype(np.float64) / np.maximum(n_true, 1), 0.0)
    ap = np.where((n_true == 0) & (n_pred == 0), 1.0, ap)
    ap = np.where((n_true == 0) ^ (n_pred == 0), 0.0, ap)
    return ap


def frame_vertex_aps(gt_adj: np.ndarray, pred_scores: np.ndarray, matched_pred_of_gt: np.ndarray) -> np.ndarray:
    """The 2N vertex APs of one frame: N rows (successors) then N columns (predecessors)."""
    s = score_matrix(gt_adj, pred_scores, matched_pred_of_gt)
    a = gt_adj.astype(np.int64)
    return vertex_ap_rows(np.concatenate([s, s.T]), np.concatenate([a, a.T]))
