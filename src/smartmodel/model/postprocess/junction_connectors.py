"""Junction connectors: lanes through an intersection, completed from the lanes that arrive at and leave it.

Inside an intersection there are no lane markings, so the satellite image does not show the connector lanes
(turns, and the through lanes across the box) that carry most of a lane graph's links; a model that finds lanes in
the pixels finds the lanes before and after the junction and misses the connectors between them. Here every pair
(arriving lane i, departing lane j) among a frame's best predictions whose gap is plausible for a junction gets a
connector: a cubic Bézier from i's end to j's start along their end tangents (handles 0.4 × the chord, the usual
circular-arc approximation; HD maps draw connectors this way), with the links i → connector → j and the score
``score_scale × min(s_i, s_j)``, so the connectors rank below the lanes they join.

A pair is plausible when the gap is ``min_gap_m``–``max_gap_m``, the start of j lies ahead of i's end and i's end
behind j's start (cosines ≥ ``ahead_cos``), and the turn is at most ``max_turn_deg`` (no U-turns). The lanes to
join are the ``max_lanes`` best predictions scoring ≥ ``min_score``, with near-duplicates (mean point distance
< ``nms_m``) dropped. Predictions are kept as they are; connectors are appended after them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smartdata.geometry.polyline import resample_by_arc_length


@dataclass(frozen=True)
class ConnectorSettings:
    max_lanes: int = 30  # best-scoring lanes considered as junction ends
    min_score: float = 0.03
    nms_m: float = 1.5  # lanes closer than this (mean point distance) to a better one are duplicates
    min_gap_m: float = 2.0  # end → start gaps below this are continuations, not junctions
    max_gap_m: float = 40.0  # wider than an urban intersection
    ahead_cos: float = 0.2  # cos of the angle between a lane's end tangent and the gap (and the gap and j's start)
    max_turn_deg: float = 150.0
    score_scale: float = 0.25
    handle: float = 0.4  # Bézier handle length as a fraction of the chord


def complete_junctions(
    points_m: np.ndarray, scores: np.ndarray, topology: np.ndarray, settings: ConnectorSettings = ConnectorSettings()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``points_m [N, P, 3]``, ``scores [N]``, ``topology [N, N]`` → the same with M connectors appended:
    ``[N + M, P, 3]`` float32, ``[N + M]``, ``[N + M, N + M]`` (connector links 1.0)."""
    n, p = points_m.shape[0], points_m.shape[1]
    ends = _junction_ends(points_m, scores, settings)
    if len(ends) < 2:
        return points_m, scores, topology
    sel = points_m[ends, :, :2].astype(np.float64)
    end_xy, start_xy = sel[:, -1], sel[:, 0]
    end_dir = _unit(sel[:, -1] - sel[:, -2])
    start_dir = _unit(sel[:, 1] - sel[:, 0])
    gap = start_xy[None, :] - end_xy[:, None]  # [i, j]
    gap_m = np.linalg.norm(gap, axis=-1)
    gap_dir = gap / np.maximum(gap_m, 1e-9)[..., None]
    ok = (gap_m >= settings.min_gap_m) & (gap_m <= settings.max_gap_m)
    ok &= np.einsum("ik,ijk->ij", end_dir, gap_dir) >= settings.ahead_cos
    ok &= np.einsum("jk,ijk->ij", start_dir, gap_dir) >= settings.ahead_cos
    ok &= end_dir @ start_dir.T >= math.cos(math.radians(settings.max_turn_deg))
    np.fill_diagonal(ok, False)
    ii, jj = np.nonzero(ok)
    if not len(ii):
        return points_m, scores, topology
    samples = 8 * p
    xy = _bezier(end_xy[ii], end_dir[ii], start_xy[jj], start_dir[jj], settings.handle, samples)
    z = np.linspace(points_m[ends[ii], -1, 2], points_m[ends[jj], 0, 2], samples, axis=1)  # [M, samples]
    curves = np.concatenate([xy, z[..., None]], axis=-1)
    connectors = np.stack([resample_by_arc_length(c, p) for c in curves]).astype(np.float32)
    m = len(ii)
    out_scores = np.concatenate([scores, settings.score_scale * np.minimum(scores[ends[ii]], scores[ends[jj]])])
    out_topology = np.zeros((n + m, n + m), dtype=topology.dtype)
    out_topology[:n, :n] = topology
    out_topology[ends[ii], n + np.arange(m)] = 1.0
    out_topology[n + np.arange(m), ends[jj]] = 1.0
    return np.concatenate([points_m.astype(np.float32), connectors]), out_scores, out_topology


def _junction_ends(points_m: np.ndarray, scores: np.ndarray, settings: ConnectorSettings) -> np.ndarray:
    """Indices of the best ``max_lanes`` lanes scoring ≥ ``min_score``, near-duplicates of better ones dropped."""
    keep: list[int] = []
    for i in np.argsort(-scores, kind="stable"):
        if scores[i] < settings.min_score or len(keep) >= settings.max_lanes:
            break
        if keep:
            mean_dist = np.linalg.norm(points_m[keep, :, :2] - points_m[i, :, :2], axis=-1).mean(axis=1)
            if mean_dist.min() < settings.nms_m:
                continue
        keep.append(int(i))
    return np.array(keep, dtype=np.int64)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def _bezier(p0: np.ndarray, d0: np.ndarray, p1: np.ndarray, d1: np.ndarray, handle: float, samples: int) -> np.ndarray:
    """Cubic Béziers ``[M, samples, 2]`` from p0 (leaving along d0) to p1 (arriving along d1)."""
    h = handle * np.linalg.norm(p1 - p0, axis=-1, keepdims=True)
    c0, c1 = p0 + h * d0, p1 - h * d1
    s = np.linspace(0.0, 1.0, samples)[None, :, None]
    return (
        (1 - s) ** 3 * p0[:, None]
        + 3 * (1 - s) ** 2 * s * c0[:, None]
        + 3 * (1 - s) * s**2 * c1[:, None]
        + s**3 * p1[:, None]
    )
