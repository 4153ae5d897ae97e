"""SD encoder: OSM polylines → tokens.

Each polyline p ∈ R^{N×2} (ego metres, normalised by the region half-extents) is embedded point-wise with
sinusoids, flattened with its attribute vector α, projected by an MLP, and the m′ tokens attend to each
other in a Transformer encoder (padding masked).  ``points [B, M, N, 2], attrs [B, M, A], mask [B, M]``
→ ``tokens [B, M, D]``.
"""

from __future__ import annotations

import torch
from torch import nn

from .positional import sinusoidal

NUM_FREQS = 8


class SDEncoder(nn.Module):
    def __init__(
        self,
        *,
        d_model: int,
        n_heads: int,
        layers: int,
        num_points: int,
        num_attributes: int,
        ffn_dim: int,
        dropout: float,
    ) -> None:
        super().__init__()
        in_dim = num_points * 2 * 2 * NUM_FREQS + num_attributes
        self.proj = nn.Sequential(nn.Linear(in_dim, d_model), nn.ReLU(), nn.Linear(d_model, d_model))
        layer = nn.TransformerEncoderLayer(d_model, n_heads, ffn_dim, dropout, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)

    def forward(self, points: torch.Tensor, attrs: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        b, m, n, _ = points.shape
        x = torch.cat([sinusoidal(points, NUM_FREQS).reshape(b, m, -1), attrs], dim=-1)  # [B, M, N·2·2F + A]
        tokens = self.proj(x)  # [B, M, D]
        pad = ~mask
        pad[pad.all(dim=1), 0] = False  # a frame without polylines attends to one (zeroed) slot, not to nothing
        tokens = self.encoder(tokens, src_key_padding_mask=pad)
        return tokens * mask[..., None]
