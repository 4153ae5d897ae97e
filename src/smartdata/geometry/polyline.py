"""The polyline toolbox every module uses: arc length, resampling, clipping to a box.

A polyline is an array ``[N, D]`` (D = 2 or 3) of vertices in order; segments join consecutive vertices.
Clipping and resampling interpolate every coordinate linearly along the segment, so z follows x/y.
"""

from __future__ import annotations

import numpy as np

from .region import EgoRegion


def cumulative_length_m(points: np.ndarray) -> np.ndarray:
    """Arc length at each vertex, ``[N]``, starting at 0."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def length_m(points: np.ndarray) -> float:
    c = cumulative_length_m(points)
    return float(c[-1]) if len(c) else 0.0


def interpolate_at_fractions(points: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Points at the given arc-length fractions in [0, 1] (``[K]`` → ``[K, D]``)."""
    pts = np.asarray(points, dtype=np.float64)
    fr = np.clip(np.asarray(fractions, dtype=np.float64), 0.0, 1.0)
    if len(pts) == 0:
        raise ValueError("cannot interpolate an empty polyline")
    cum = cumulative_length_m(pts)
    total = cum[-1]
    if len(pts) == 1 or total <= 0.0:
        return np.repeat(pts[:1], len(fr), axis=0)
    targets = fr * total
    idx = np.clip(np.searchsorted(cum, targets, side="right") - 1, 0, len(pts) - 2)
    seg_len = cum[idx + 1] - cum[idx]
    t = np.where(seg_len > 0, (targets - cum[idx]) / np.where(seg_len > 0, seg_len, 1.0), 0.0)
    return pts[idx] + (pts[idx + 1] - pts[idx]) * t[:, None]


def resample_by_arc_length(points: np.ndarray, num_points: int) -> np.ndarray:
    """``num_points`` vertices evenly spaced by arc length, first and last vertex kept exactly."""
    if num_points < 2:
        raise ValueError(f"num_points must be at least 2, got {num_points}")
    pts = np.asarray(points, dtype=np.float64)
    out = interpolate_at_fractions(pts, np.linspace(0.0, 1.0, num_points))
    out[0], out[-1] = pts[0], pts[-1]
    return out


PARALLEL_EPS_M = 1e-9  # |dx| or |dy| of a segment below a nanometre: parallel to that edge (qk / pk would overflow)


def _clip_intervals(p0: np.ndarray, d: np.ndarray, region: EgoRegion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liang–Barsky for all segments at once: (t0 [S], t1 [S], inside [S]) of p0 + t·d within the box."""
    t0 = np.zeros(len(p0))
    t1 = np.ones(len(p0))
    ok = np.ones(len(p0), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for pk, qk in (
            (-d[:, 0], p0[:, 0] - region.x_min_m),
            (d[:, 0], region.x_max_m - p0[:, 0]),
            (-d[:, 1], p0[:, 1] - region.y_min_m),
            (d[:, 1], region.y_max_m - p0[:, 1]),
        ):
            parallel = np.abs(pk) <= PARALLEL_EPS_M  # a segment this flat along the axis never crosses the edge
            ok &= ~(parallel & (qk < 0.0))
            r = qk / np.where(parallel, 1.0, pk)
            t0 = np.where(~parallel & (pk < 0.0), np.maximum(t0, r), t0)
            t1 = np.where(~parallel & (pk > 0.0), np.minimum(t1, r), t1)
    ok &= t0 <= t1
    return t0, t1, ok


def clip_to_region_with_arcs(
    points: np.ndarray, region: EgoRegion, min_length_m: float = 1e-6
) -> list[tuple[np.ndarray, float, float]]:
    """Pieces of the polyline inside the box (x/y), in order, each with its arc-length range on the input.

    Returns ``[(piece [K, D], s_start_m, s_end_m), …]``. A polyline that leaves and re-enters gives two
    pieces. Pieces shorter than ``min_length_m`` (touching a corner, grazing an edge) are dropped.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return []
    x, y = pts[:, 0], pts[:, 1]
    if (
        x.min() >= region.x_min_m
        and x.max() <= region.x_max_m
        and y.min() >= region.y_min_m
        and y.max() <= region.y_max_m
    ):
        total = float(cumulative_length_m(pts)[-1])
        return [(pts.copy(), 0.0, total)] if total >= min_length_m else []
    if x.max() < region.x_min_m or x.min() > region.x_max_m or y.max() < region.y_min_m or y.min() > region.y_max_m:
        return []
    cum = cumulative_length_m(pts)
    p0, d = pts[:-1], np.diff(pts, axis=0)
    t0, t1, ok = _clip_intervals(p0, d, region)
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:
        return []
    # a new piece starts where the previous segment was not inside up to its end or this one starts late
    prev_ok = np.concatenate([[False], ok[:-1]])
    prev_full_end = np.concatenate([[False], t1[:-1] >= 1.0])
    starts = ~(prev_ok & prev_full_end & (t0 <= 0.0))
    out = []
    seg_len = cum[1:] - cum[:-1]
    group_starts = [i for i in idx if starts[i]]
    for gi, g in enumerate(group_starts):
        members = [g]
        k = g + 1
        while k < len(ok) and ok[k] and not starts[k]:
            members.append(k)
            k += 1
        segs = np.array(members)
        first = p0[segs[0]] + d[segs[0]] * t0[segs[0]]
        ends = p0[segs] + d[segs] * t1[segs][:, None]
        piece = np.vstack([first[None, :], ends])
        keep = np.concatenate([[True], np.any(np.abs(np.diff(piece, axis=0)) > 0, axis=1)])
        piece = piece[keep]
        a = float(cum[segs[0]] + t0[segs[0]] * seg_len[segs[0]])
        b = float(cum[segs[-1]] + t1[segs[-1]] * seg_len[segs[-1]])
        if len(piece) >= 2 and b - a >= min_length_m:
            out.append((piece, a, b))
    return out


def clip_to_region(points: np.ndarray, region: EgoRegion, min_length_m: float = 1e-6) -> list[np.ndarray]:
    """Pieces of the polyline inside the box (see :func:`clip_to_region_with_arcs`)."""
    return [piece for piece, _, _ in clip_to_region_with_arcs(points, region, min_length_m)]


def inside_region(points: np.ndarray, region: EgoRegion, tol_m: float = 1e-6) -> np.ndarray:
    """Boolean mask ``[N]``: vertex lies in the box (with tolerance)."""
    pts = np.asarray(points)
    return (
        (pts[:, 0] >= region.x_min_m - tol_m)
        & (pts[:, 0] <= region.x_max_m + tol_m)
        & (pts[:, 1] >= region.y_min_m - tol_m)
        & (pts[:, 1] <= region.y_max_m + tol_m)
    )
