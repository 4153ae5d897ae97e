"""SD proposals that fill the image's gaps: an SD-baseline proposal lying on a lane already traced in the dense
fields is dropped, so the traced lane (sub-metre, from the pixels) seeds that lane's query and the OSM guess
(metres off) seeds only lanes the tracing missed.

    covered_m(sd01 [B, N, P, 3], traced01 [B, K, P, 3], traced_mask [B, K]) → [B, N] metres
    gap_fill_mask(sd_mask [B, N], covered [B, N], radius_m) → [B, N] bool

``covered_m`` is the mean, over an SD proposal's points, of the ground distance (x, y, ego metres) to the nearest
segment of any traced lane of the same frame (``inf`` without one). A proposal whose mean is below ``radius_m``
(``[model] sd_gap_fill_m``) leaves its slot: the slot becomes a free query. Points are the model's normalised ones
(``point_norm``).
"""

from __future__ import annotations

import torch

from ..point_norm import denormalise_points


def covered_m(sd01: torch.Tensor, traced01: torch.Tensor, traced_mask: torch.Tensor) -> torch.Tensor:
    p = denormalise_points(sd01[..., :2])  # [B, N, P, 2]
    t = denormalise_points(traced01[..., :2])  # [B, K, P, 2]
    a, ab = t[:, :, :-1], t[:, :, 1:] - t[:, :, :-1]  # segments [B, K, S, 2]
    rel = p[:, :, :, None, None, :] - a[:, None, None]  # [B, N, P, K, S, 2]
    len2 = (ab * ab).sum(-1).clamp_min(1e-9)[:, None, None]  # [B, 1, 1, K, S]
    u = ((rel * ab[:, None, None]).sum(-1) / len2).clamp(0, 1)
    d = (rel - u[..., None] * ab[:, None, None]).norm(dim=-1)  # [B, N, P, K, S]
    d = d.amin(-1).masked_fill(~traced_mask[:, None, None, :], float("inf"))  # [B, N, P, K]
    return d.amin(-1).mean(-1)  # [B, N]


def gap_fill_mask(sd_mask: torch.Tensor, covered: torch.Tensor, radius_m: float) -> torch.Tensor:
    return sd_mask & ~(covered < radius_m)
