"""The dense heads' fields (``dense_heads``) read at arbitrary ego points, for the prediction-time steps that check
or move lanes against them (``field_rescore``, ``field_refine``).

The fields lie on the ``dense_targets`` grid (row 0 at the front, column 0 on the left, cells covering the ego
region); they are sampled bilinearly, and the heat is also turned into the distance it implies: the target heat is
exp(−d² / 2σ²), so d = σ·√(−2 ln heat).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

from ..dense_targets import DenseTargetConfig

FAR_M = 5.0  # a point the heat puts off every lane
EPS = 1e-6


def _grid(points_m: torch.Tensor, region: EgoRegion) -> torch.Tensor:
    """Ego (x, y) metres ``[..., 2]`` → grid_sample coordinates (u along the columns, v along the rows) in [−1, 1]."""
    u = (region.y_max_m - points_m[..., 1]) / region.width_m * 2 - 1
    v = (region.x_max_m - points_m[..., 0]) / region.length_m * 2 - 1
    return torch.stack([u, v], dim=-1)


def sample_fields(
    points_m: torch.Tensor,
    dense: dict,
    targets: DenseTargetConfig = DenseTargetConfig(),
    region: EgoRegion = DEFAULT_REGION,
    only: tuple[str, ...] = ("heat", "offset", "direction"),
) -> dict:
    """The heads' raw fields (``dense``, each [B, C, H, W]) sampled bilinearly at ego points ``points_m``
    [B, ..., 2]: ``offset`` [B, ..., 2] metres, ``direction`` [B, ..., 2] unit, ``ends`` [B, ...] logits, and from
    the heat ``heat_m`` [B, ...], the distance to a centreline it implies (σ·√(−2 ln heat), at most ``FAR_M``)."""
    b, lead = points_m.shape[0], points_m.shape[1:-1]
    grid = _grid(points_m.float(), region).reshape(b, -1, 1, 2)
    out = {}
    for name in only:
        s = F.grid_sample(dense[name].float(), grid, mode="bilinear", padding_mode="border", align_corners=False)
        s = s[..., 0].transpose(1, 2).reshape(b, *lead, -1)  # [B, ..., C]
        if name == "heat":
            heat = s[..., 0].sigmoid().clamp(EPS, 1.0)
            out["heat_m"] = (targets.sigma_m * torch.sqrt(-2.0 * torch.log(heat))).clamp(max=FAR_M)
        elif name == "direction":
            out[name] = F.normalize(s, dim=-1)
        else:
            out[name] = s[..., 0] if s.shape[-1] == 1 else s
    return out
