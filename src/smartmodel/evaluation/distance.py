"""Relaxed lane distance D(g, p) = F(g, p) · r(g) for every GT–prediction pair of every frame.

r(g) = max(0.5, 1 − 0.005 · min_k ‖g_k‖₂): far lanes are judged more leniently (the norm is taken in
float32, as the devkit does). Pairs that cannot come below the largest threshold are skipped exactly:
F ≥ max(‖g_1 − p_1‖, ‖g_n − p_m‖), so when that bound times r(g) is ≥ ``max_threshold_m`` the pair gets
D = inf, which changes no match and no nearest-GT choice below the threshold.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from .frame_data import LaneSet
from .frechet import frechet_batch


def _stack_by_length(points: np.ndarray | Sequence[np.ndarray]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Lanes grouped by point count: ``{n: (indices [K], float32 points [K, n, 3])}``."""
    if isinstance(points, np.ndarray):  # LaneSet keeps [N, P, 3] when every lane has P points
        return {points.shape[1]: (np.arange(len(points)), points)}
    lengths = {len(p) for p in points}
    if len(lengths) == 1:  # the usual case: every lane has 11 points
        return {lengths.pop(): (np.arange(len(points)), np.stack(points))}
    groups: dict[int, list[int]] = defaultdict(list)
    for i, p in enumerate(points):
        groups[len(p)].append(i)
    return {n: (np.array(idx), np.stack([points[i] for i in idx])) for n, idx in groups.items()}


def _relaxation_of_stacks(stacks: dict[int, tuple[np.ndarray, np.ndarray]], n: int) -> np.ndarray:
    r = np.zeros(n)
    for idx, pts in stacks.values():
        e = np.linalg.norm(pts.astype(np.float32), axis=-1).min(axis=1).astype(np.float64)
        r[idx] = np.maximum(0.5, 1.0 - 0.005 * e)
    return r


def relaxed_distances(pairs: list[tuple[LaneSet, LaneSet]], max_threshold_m: float = 3.0) -> list[np.ndarray]:
    """For each (gt, pred) frame pair, the ``[N, M]`` matrix of D (inf where provably ≥ the threshold)."""
    out: list[np.ndarray] = []
    jobs: dict[tuple[int, int], list] = defaultdict(list)  # (n_gt_pts, n_pred_pts) → [(frame, gi, pj, ga, pa)]
    factors = []
    for f, (gt, pred) in enumerate(pairs):
        n, m = len(gt), len(pred)
        out.append(np.full((n, m), np.inf))
        if n == 0 or m == 0:
            factors.append(np.zeros(n))
            continue
        gs, ps = _stack_by_length(gt.points), _stack_by_length(pred.points)
        r = _relaxation_of_stacks(gs, n)
        factors.append(r)
        for ng, (gi, ga) in gs.items():
            for mp, (pj, pa) in ps.items():
                bound = _end_point_bound(ga, pa) * r[gi][:, None]
                ii, jj = np.nonzero(bound < max_threshold_m)
                if len(ii):
                    jobs[(ng, mp)].append((f, gi[ii], pj[jj], ga[ii], pa[jj]))
    for items in jobs.values():
        dist = frechet_batch(np.concatenate([it[3] for it in items]), np.concatenate([it[4] for it in items]))
        s = 0
        for f, gi, pj, _, _ in items:
            k = len(gi)
            out[f][gi, pj] = dist[s : s + k] * factors[f][gi]
            s += k
    return out


def _end_point_bound(ga: np.ndarray, pa: np.ndarray) -> np.ndarray:
    """max(‖g_1 − p_1‖, ‖g_n − p_m‖) for ``ga [n, P, 3]``, ``pa [m, Q, 3]`` → ``[n, m]`` float64, computed with the
    very operations of the Fréchet cell distance (difference, squares summed in x, y, z order, square root), so that
    the bound never exceeds F. Coordinates first, so that every operation runs on contiguous ``[n, m]`` arrays."""
    g = ga[:, [0, -1], :].astype(np.float64).transpose(1, 2, 0)  # [2, 3, n]
    p = pa[:, [0, -1], :].astype(np.float64).transpose(1, 2, 0)  # [2, 3, m]
    ends = []
    for e in (0, 1):
        dx = g[e, 0][:, None] - p[e, 0][None, :]
        dy = g[e, 1][:, None] - p[e, 1][None, :]
        dz = g[e, 2][:, None] - p[e, 2][None, :]
        ends.append(np.sqrt(dx * dx + dy * dy + dz * dz))
    return np.maximum(ends[0], ends[1])
