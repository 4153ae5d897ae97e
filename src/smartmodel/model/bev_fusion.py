"""BEV fusion: a learnable BEV query map that attends first to the SD tokens, then to the satellite features.

Queries ``[B, H·W, D]`` (+ sinusoidal positions of the cell centres, + the SD geometry field when enabled). Per layer: cross-attention to SD
tokens (keys padded by the SD mask), deformable attention into the satellite feature pyramid around
each cell's own location (the crop is aligned with the BEV grid, so a cell's reference point is its
normalised image position), then an FFN. ``modality`` switches either source off (the ablation).
Output: BEV features ``[B, D, H, W]``.
"""

from __future__ import annotations

import torch
from torch import nn

from .deformable_attention import MSDeformAttn
from .positional import bev_grid_positions, sinusoidal


class BEVFusion(nn.Module):
    def __init__(self, d_model: int, n_heads: int, bev_h: int, bev_w: int, n_levels: int, n_points: int, ffn_dim: int, dropout: float, modality: str) -> None:
        super().__init__()
        self.h, self.w, self.modality = bev_h, bev_w, modality
        self.query = nn.Parameter(torch.randn(bev_h * bev_w, d_model) * 0.02)
        self.pos = nn.Linear(2 * 2 * 16, d_model)
        self.register_buffer("ref", bev_grid_positions(bev_h, bev_w), persistent=False)
        self.sd_attn = nn.MultiheadAttention(d_model, n_heads, dropout, batch_first=True)
        self.sat_attn = MSDeformAttn(d_model, n_heads, n_levels, n_points)
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(d_model), nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(nn.Linear(d_model, ffn_dim), nn.ReLU(), nn.Dropout(dropout), nn.Linear(ffn_dim, d_model))

    def forward(self, sd_tokens: torch.Tensor | None, sd_mask: torch.Tensor | None, sat_feats: list[torch.Tensor] | None,
                sd_field: torch.Tensor | None = None) -> torch.Tensor:
        b = (sd_tokens if sd_tokens is not None else sat_feats[0]).shape[0]
        pos = self.pos(sinusoidal(self.ref * 2 - 1, 16))  # [H·W, D]
        q = (self.query + pos).unsqueeze(0).expand(b, -1, -1)  # [B, H·W, D]
        if sd_field is not None:  # the explicit SD geometry of each cell (SDField), when enabled
            q = q + sd_field
        if sd_tokens is not None and self.modality in ("both", "sd"):
            pad = ~sd_mask
            pad[pad.all(dim=1), 0] = False
            a, _ = self.sd_attn(q, sd_tokens, sd_tokens, key_padding_mask=pad, need_weights=False)
            q = self.norm1(q + a)
        if sat_feats is not None and self.modality in ("both", "sat"):
            q = self.norm2(q + self.sat_attn(q + pos, self.ref.unsqueeze(0).expand(b, -1, -1), sat_feats))
        q = self.norm3(q + self.ffn(q))
        return q.transpose(1, 2).reshape(b, -1, self.h, self.w)  # [B, D, H, W]
