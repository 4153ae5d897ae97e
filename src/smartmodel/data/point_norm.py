"""Lane points in metres ↔ the model's normalised [0, 1] coordinates, derived from the one ego region.

x ∈ [x_min − m, x_max + m], y ∈ [y_min − m, y_max + m], z ∈ [−Z, Z] map linearly to [0, 1], with the margin
m = ``POINT_NORM_MARGIN_M`` so that points on the region's edge stay reachable by a sigmoid head, and
Z = ``Z_HALF_RANGE_M`` (``smartdata.geometry.region``). SD points use a plainer form: metres / half-extents.
"""

from __future__ import annotations

import numpy as np
import torch

from smartdata.geometry.region import DEFAULT_REGION, POINT_NORM_MARGIN_M, Z_HALF_RANGE_M

_R = DEFAULT_REGION.expanded(POINT_NORM_MARGIN_M)
RANGE_LO = torch.tensor([_R.x_min_m, _R.y_min_m, -Z_HALF_RANGE_M])  # [3] metres
RANGE_HI = torch.tensor([_R.x_max_m, _R.y_max_m, Z_HALF_RANGE_M])  # [3] metres
HALF_EXTENT_M = np.array(DEFAULT_REGION.half_extent_m, dtype=np.float32)  # [2]: SD points / this ∈ [−1, 1]


def normalise_points(points_m: torch.Tensor) -> torch.Tensor:
    """Ego metres ``[..., 3]`` → [0, 1] (clamped)."""
    lo, hi = RANGE_LO.to(points_m), RANGE_HI.to(points_m)
    return ((points_m - lo) / (hi - lo)).clamp(0, 1)


def denormalise_points(points01: torch.Tensor) -> torch.Tensor:
    """Normalised ``[..., 3]`` (or ``[..., 2]``: x, y only) → ego metres."""
    c = points01.shape[-1]
    lo, hi = RANGE_LO[:c].to(points01), RANGE_HI[:c].to(points01)
    return points01 * (hi - lo) + lo
