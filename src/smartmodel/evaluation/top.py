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

from collections import defaultdict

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
    return vertex_aps_of_frames([(gt_adj, pred_scores, [matched_pred_of_gt])])[0][0]


def vertex_aps_of_frames(
    frames: list[tuple[np.ndarray, np.ndarray, list[np.ndarray]]], max_rows: int = 32768
) -> list[list[np.ndarray]]:
    """``frame_vertex_aps`` for many frames ``(gt_adj [N, N], pred_scores [M, M], [matched_pred_of_gt [N]] per
    threshold)`` → per frame, per threshold, the 2N vertex APs. Rows are independent, so the rows of all frames with
    the same N are ranked in one call (up to ``max_rows`` at a time): a few calls instead of one per frame."""
    out: list[list[np.ndarray]] = [[] for _ in frames]
    by_size: dict[int, list[int]] = defaultdict(list)
    for f, (adj, _, _) in enumerate(frames):
        by_size[len(adj)].append(f)
    for n, idx in by_size.items():
        per_frame = 2 * n * len(frames[idx[0]][2])
        step = max(1, max_rows // max(per_frame, 1))
        for c in range(0, len(idx), step):
            chunk = idx[c : c + step]
            scores, truth = [], []
            for f in chunk:
                adj, pred, matched = frames[f]
                a = adj.astype(np.int8)
                for m in matched:
                    s = score_matrix(adj, pred, m)
                    scores += [s, s.T]
                    truth += [a, a.T]
            aps = vertex_ap_rows(np.concatenate(scores), np.concatenate(truth))
            for k, f in enumerate(chunk):
                mine = aps[k * per_frame : (k + 1) * per_frame]
                out[f] = [mine[t * 2 * n : (t + 1) * 2 * n] for t in range(len(frames[f][2]))]
    return out
