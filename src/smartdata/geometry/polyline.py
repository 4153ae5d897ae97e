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


def _clip_segment(p0: np.ndarray, p1: np.ndarray, region: EgoRegion) -> tuple[float, float] | None:
    """Liang–Barsky: parameter interval [t0, t1] of segment p0→p1 inside the box, or None."""
    d = p1[:2] - p0[:2]
    t0, t1 = 0.0, 1.0
    for p, q in (
        (-d[0], p0[0] - region.x_min_m),
        (d[0], region.x_max_m - p0[0]),
        (-d[1], p0[1] - region.y_min_m),
        (d[1], region.y_max_m - p0[1]),
    ):
        if p == 0.0:
            if q < 0.0:
                return None
            continue
        r = q / p
        if p < 0.0:
            if r > t1:
                return None
            t0 = max(t0, r)
        else:
            if r < t0:
                return None
            t1 = min(t1, r)
    return (t0, t1)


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
    cum = cumulative_length_m(pts)
    pieces: list[tuple[list[np.ndarray], float, float]] = []
    current: list[np.ndarray] = []
    s_start = 0.0
    s_end = 0.0

    def close() -> None:
        nonlocal current
        if current:
            pieces.append((current, s_start, s_end))
            current = []

    for i in range(len(pts) - 1):
        p0, p1 = pts[i], pts[i + 1]
        interval = _clip_segment(p0, p1, region)
        if interval is None:
            close()
            continue
        t0, t1 = interval
        seg_len = cum[i + 1] - cum[i]
        if t0 > 0.0:
            close()
        if not current:
            current = [p0 + (p1 - p0) * t0]
            s_start = cum[i] + t0 * seg_len
        current.append(p0 + (p1 - p0) * t1)
        s_end = cum[i] + t1 * seg_len
        if t1 < 1.0:
            close()
    close()
    out = []
    for verts, a, b in pieces:
        piece = np.array(verts)
        # drop repeated vertices produced by segments that end exactly on the boundary
        keep = np.concatenate([[True], np.any(np.abs(np.diff(piece, axis=0)) > 0, axis=1)])
        piece = piece[keep]
        if len(piece) >= 2 and b - a >= min_length_m:
            out.append((piece, float(a), float(b)))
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
