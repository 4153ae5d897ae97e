"""Conversions between a lane's normalised points and BEV reference locations.

Lane points are normalised over the region plus a margin (``point_norm.RANGE_LO/HI``); BEV references are
(column u, row v) ∈ [0, 1]² of the 100 m × 50 m grid (front at row 0): ego x = 50 − 100 v, y = 25 − 50 u.
"""

from __future__ import annotations

import torch

from smartdata.geometry.region import DEFAULT_REGION

from ..data.point_norm import RANGE_HI, RANGE_LO

X_MAX_M, Y_MAX_M = DEFAULT_REGION.x_max_m, DEFAULT_REGION.y_max_m  # the BEV grid's row 0 / column 0 (front, left)
LENGTH_M, WIDTH_M = DEFAULT_REGION.length_m, DEFAULT_REGION.width_m


def points01_to_uv(points01: torch.Tensor) -> torch.Tensor:
    """``[..., 3]`` normalised lane points → ``[..., 2]`` BEV (u, v), clamped to [0, 1]."""
    lo, hi = RANGE_LO.to(points01), RANGE_HI.to(points01)
    xy = points01[..., :2] * (hi[:2] - lo[:2]) + lo[:2]
    return torch.stack([(Y_MAX_M - xy[..., 1]) / WIDTH_M, (X_MAX_M - xy[..., 0]) / LENGTH_M], dim=-1).clamp(0.0, 1.0)


def uv_to_points01(uv: torch.Tensor, num_points: int) -> torch.Tensor:
    """``[B, Q, 2]`` BEV (u, v) → ``[B, Q, num_points, 3]``: a degenerate lane at that location (z = 0 m)."""
    lo, hi = RANGE_LO.to(uv), RANGE_HI.to(uv)
    x01 = (X_MAX_M - LENGTH_M * uv[..., 1] - lo[0]) / (hi[0] - lo[0])
    y01 = (Y_MAX_M - WIDTH_M * uv[..., 0] - lo[1]) / (hi[1] - lo[1])
    z01 = (0.0 - lo[2]) / (hi[2] - lo[2])
    p = torch.stack([x01, y01, torch.full_like(x01, float(z01))], dim=-1)
    return p[:, :, None, :].expand(-1, -1, num_points, -1)


def sampling_references(points01: torch.Tensor, k: int) -> torch.Tensor:
    """``[B, Q, P, 3]`` → ``[B, Q, k, 2]``: k BEV references spread evenly along each lane."""
    idx = torch.linspace(0, points01.shape[2] - 1, k).round().long()
    return points01_to_uv(points01[:, :, idx])
