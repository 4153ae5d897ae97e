"""Relaxed lane distance D(g, p) = F(g, p) · r(g) for every GT–prediction pair of every frame.

r(g) = max(0.5, 1 − 0.005 · min_k ‖g_k‖₂): far lanes are judged more leniently (the norm is taken in
float32, as the devkit does). Pairs that cannot come below the largest threshold are skipped exactly:
F ≥ max(‖g_1 − p_1‖, ‖g_n − p_m‖), so when that bound times r(g) is ≥ ``max_threshold_m`` the pair gets
D = inf, which changes no match and no nearest-GT choice below the threshold.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .frame_data import LaneSet
from .frechet import frechet_batch


def relaxation_factor(gt_points: list[np.ndarray]) -> np.ndarray:
    """``[N]`` float64: max(0.5, 1 − 0.005 · distance of the lane's closest point to the ego)."""
    if not gt_points:
        return np.zeros(0)
    e = np.array([float(np.min(np.linalg.norm(p.astype(np.float32), axis=1))) for p in gt_points], dtype=np.float64)
    return np.maximum(0.5, 1.0 - 0.005 * e)


def _stack_by_length(points: list[np.ndarray]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    groups: dict[int, list[int]] = defaultdict(list)
    for i, p in enumerate(points):
        groups[len(p)].append(i)
    return {n: (np.array(idx), np.stack([points[i] for i in idx]).astype(np.float64)) for n, idx in groups.items()}


def relaxed_distances(pairs: list[tuple[LaneSet, LaneSet]], max_threshold_m: float = 3.0) -> list[np.ndarray]:
    """For each (gt, pred) frame pair, the ``[N, M]`` matrix of D (inf where provably ≥ the threshold)."""
    out: list[np.ndarray] = []
    jobs: dict[tuple[int, int], list] = defaultdict(list)  # (n_gt_pts, n_pred_pts) → [(frame, gi, pj)]
    gt_stacks, pr_stacks, factors = [], [], []
    for f, (gt, pred) in enumerate(pairs):
        n, m = len(gt), len(pred)
        out.append(np.full((n, m), np.inf))
        r = relaxation_factor(gt.points)
        factors.append(r)
        gs, ps = _stack_by_length(gt.points), _stack_by_length(pred.points)
        gt_stacks.append(gs)
        pr_stacks.append(ps)
        if n == 0 or m == 0:
            continue
        for ng, (gi, ga) in gs.items():
            for mp, (pj, pa) in ps.items():
                first = np.linalg.norm(ga[:, None, 0, :] - pa[None, :, 0, :], axis=-1)
                last = np.linalg.norm(ga[:, None, -1, :] - pa[None, :, -1, :], axis=-1)
                bound = np.maximum(first, last) * r[gi][:, None]
                ii, jj = np.nonzero(bound < max_threshold_m)
                if len(ii):
                    jobs[(ng, mp)].append((f, gi[ii], pj[jj], ga[ii], pa[jj]))
    for (_, _), items in jobs.items():
        a = np.concatenate([it[3] for it in items])
        b = np.concatenate([it[4] for it in items])
        dist = frechet_batch(a, b)
        s = 0
        for f, gi, pj, _, _ in items:
            k = len(gi)
            out[f][gi, pj] = dist[s : s + k] * factors[f][gi]
            s += k
    return out
