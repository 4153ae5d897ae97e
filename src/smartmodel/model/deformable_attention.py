"""Multi-scale deformable attention in pure PyTorch (``grid_sample``), after Deformable DETR.

For query q with reference point r ∈ [0, 1]² and value maps V_l (levels l), heads h, points k:

    out(q) = Σ_h W_o [ Σ_l Σ_k A_{hlk}(q) · V_l^h( r + Δ_{hlk}(q) / (W_l, H_l) ) ]

with offsets Δ and weights A (softmax over l, k) predicted from q, and V_l^h(·) bilinear samples.
Shapes: query ``[B, Q, D]``, reference ``[B, Q, 2]`` (or ``[B, Q, k, 2]``: one reference per sampling
point, e.g. spread along a lane), values ``[B, D, H_l, W_l]`` → ``[B, Q, D]``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class MSDeformAttn(nn.Module):
    def __init__(self, d_model: int, n_heads: int, n_levels: int, n_points: int) -> None:
        super().__init__()
        self.h, self.l, self.k = n_heads, n_levels, n_points
        self.offsets = nn.Linear(d_model, n_heads * n_levels * n_points * 2)
        self.weights = nn.Linear(d_model, n_heads * n_levels * n_points)
        self.value_proj = nn.Linear(d_model, d_model)
        self.out_proj = nn.Linear(d_model, d_model)
        nn.init.zeros_(self.offsets.weight)
        with torch.no_grad():  # initial offsets: a small ring of points around the reference
            ang = torch.arange(n_heads, dtype=torch.float32) * (2 * torch.pi / n_heads)
            grid = torch.stack([ang.cos(), ang.sin()], -1)[:, None, None, :].repeat(1, n_levels, n_points, 1)
            grid = grid * torch.arange(1, n_points + 1, dtype=torch.float32)[None, None, :, None]
            self.offsets.bias.copy_(grid.flatten())
        nn.init.zeros_(self.weights.weight)
        nn.init.zeros_(self.weights.bias)

    def forward(self, query: torch.Tensor, reference: torch.Tensor, values: list[torch.Tensor]) -> torch.Tensor:
        b, q, d = query.shape
        dh = d // self.h
        off = self.offsets(query).view(b, q, self.h, self.l, self.k, 2)
        att = self.weights(query).view(b, q, self.h, self.l * self.k).softmax(-1).view(b, q, self.h, self.l, self.k)
        out = query.new_zeros(b, self.h, dh, q)
        for lvl, v in enumerate(values):
            _, _, hl, wl = v.shape
            val = self.value_proj(v.flatten(2).transpose(1, 2)).transpose(1, 2).reshape(b * self.h, dh, hl, wl)  # [B·h, dh, H, W]
            scale = torch.tensor([wl, hl], dtype=query.dtype, device=query.device)
            r = reference[:, :, None, None, :] if reference.dim() == 3 else reference[:, :, None, :, :]
            loc = r + off[:, :, :, lvl] / scale  # [B, Q, h, k, 2] in [0, 1]
            grid = (2 * loc - 1).permute(0, 2, 1, 3, 4).reshape(b * self.h, q, self.k, 2)
            sampled = F.grid_sample(val, grid, mode="bilinear", padding_mode="zeros", align_corners=False)  # [B·h, dh, Q, k]
            w = att[:, :, :, lvl].permute(0, 2, 1, 3).reshape(b * self.h, 1, q, self.k)
            out = out + (sampled * w).sum(-1).view(b, self.h, dh, q)
        return self.out_proj(out.reshape(b, d, q).transpose(1, 2))
