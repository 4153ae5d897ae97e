"""Sinusoidal embeddings of coordinates (NeRF/DETR style).

For a scalar u (normalised to about [−1, 1]) and F frequencies: [sin(2^k π u), cos(2^k π u)]_{k<F} (2F values).
"""

from __future__ import annotations

import math

import torch


def sinusoidal(u: torch.Tensor, num_freqs: int) -> torch.Tensor:
    """``[..., C]`` → ``[..., C · 2F]``."""
    freqs = (2.0 ** torch.arange(num_freqs, device=u.device, dtype=u.dtype)) * math.pi
    x = u[..., None] * freqs  # [..., C, F]
    return torch.cat([x.sin(), x.cos()], dim=-1).flatten(-2)


def bev_grid_positions(h: int, w: int, device: torch.device | str | None = None) -> torch.Tensor:
    """Normalised (x, y) ∈ [0, 1]² of the BEV cell centres, ``[h·w, 2]``, image convention (x → column)."""
    ys = (torch.arange(h, device=device, dtype=torch.float32) + 0.5) / h
    xs = (torch.arange(w, device=device, dtype=torch.float32) + 0.5) / w
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    return torch.stack([gx, gy], dim=-1).reshape(-1, 2)
