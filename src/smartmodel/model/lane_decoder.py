"""Lane decoder: Q centerline queries, deformable-DETR decoder layers over the BEV features.

Each layer: self-attention among queries, deformable cross-attention into the BEV map around the query's
reference point (predicted from its positional embedding, in [0, 1]²), FFN. ``[B, D, H, W]`` →
``[B, Q, D]`` and the reference points ``[B, Q, 2]``, from which the point head predicts offsets.
"""

from __future__ import annotations

import torch
from torch import nn

from .deformable_attention import MSDeformAttn


class DecoderLayer(nn.Module):
    def __init__(self, d_model: int, n_heads: int, n_points: int, ffn_dim: int, dropout: float) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d_model, n_heads, dropout, batch_first=True)
        self.cross = MSDeformAttn(d_model, n_heads, 1, n_points)
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(d_model), nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(nn.Linear(d_model, ffn_dim), nn.ReLU(), nn.Dropout(dropout), nn.Linear(ffn_dim, d_model))

    def forward(self, q: torch.Tensor, pos: torch.Tensor, ref: torch.Tensor, bev: torch.Tensor) -> torch.Tensor:
        a, _ = self.self_attn(q + pos, q + pos, q, need_weights=False)
        q = self.norm1(q + a)
        q = self.norm2(q + self.cross(q + pos, ref, [bev]))
        return self.norm3(q + self.ffn(q))


class LaneDecoder(nn.Module):
    def __init__(self, d_model: int, n_heads: int, num_queries: int, layers: int, n_points: int, ffn_dim: int, dropout: float) -> None:
        super().__init__()
        self.query = nn.Embedding(num_queries, d_model)
        self.query_pos = nn.Embedding(num_queries, d_model)
        self.ref = nn.Linear(d_model, 2)
        self.layers = nn.ModuleList(DecoderLayer(d_model, n_heads, n_points, ffn_dim, dropout) for _ in range(layers))

    def forward(self, bev: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b = bev.shape[0]
        q = self.query.weight.unsqueeze(0).expand(b, -1, -1)
        pos = self.query_pos.weight.unsqueeze(0).expand(b, -1, -1)
        ref = self.ref(pos).sigmoid()  # [B, Q, 2]
        for layer in self.layers:
            q = layer(q, pos, ref, bev)
        return q, ref  # [B, Q, D], [B, Q, 2] (image convention: x → column, y → row)
