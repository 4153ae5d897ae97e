"""BEV fusion: a learnable BEV query map that attends first to the SD tokens, then to the satellite features.

Queries ``[B, H·W, D]`` (+ sinusoidal positions of the cell centres, + the SD geometry field when enabled). Per
layer: cross-attention to SD tokens (keys padded by the SD mask), deformable attention into the satellite feature
pyramid around each cell's own location (the crop is aligned with the BEV grid, so a cell's reference point is its
normalised image position), then an FFN. ``modality`` switches either source off (the ablation).
Output: BEV features ``[B, D, H, W]``.

Inference (``fast``, eval mode): what does not depend on the input is computed once and kept (``ParameterCache``):
the cell positions' embedding and, without the SD field, the query map's projection to SD-attention queries
(20,000 × 256 × 256 per frame otherwise). The layer then runs over blocks of cells (``_in_chunks``), the SD attention
through ``scaled_dot_product_attention`` with the parameters of ``sd_attn`` (an ``nn.MultiheadAttention``, kept for
its names in checkpoints and for training), the satellite values projected once for all blocks.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import ModelConfig
from .deformable_attention import MSDeformAttn
from .inference_cache import ParameterCache
from .positional import bev_grid_positions, sinusoidal

SAT_LEVELS = 3  # C3–C5 of the backbone
POS_FREQS = 16
CHUNK_TOKENS = 4096  # cells × frames per block of the inference path


class BEVFusion(nn.Module):
    ref: torch.Tensor  # [H·W, 2] buffer: the cell centres in [0, 1]

    def __init__(
        self,
        *,
        d_model: int,
        n_heads: int,
        bev_h: int,
        bev_w: int,
        n_levels: int,
        n_points: int,
        ffn_dim: int,
        dropout: float,
        modality: str,
    ) -> None:
        super().__init__()
        self.h, self.w, self.modality = bev_h, bev_w, modality
        self.fast = True  # False: the original computation at every call
        self.query = nn.Parameter(torch.randn(bev_h * bev_w, d_model) * 0.02)
        self.pos = nn.Linear(2 * 2 * POS_FREQS, d_model)
        self.register_buffer("ref", bev_grid_positions(bev_h, bev_w), persistent=False)
        self.sd_attn = nn.MultiheadAttention(d_model, n_heads, dropout, batch_first=True)
        self.sat_attn = MSDeformAttn(d_model, n_heads, n_levels, n_points)
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(d_model), nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(
            nn.Linear(d_model, ffn_dim), nn.ReLU(), nn.Dropout(dropout), nn.Linear(ffn_dim, d_model)
        )
        self._pos_cache: ParameterCache[torch.Tensor] = ParameterCache()
        self._sd_query_cache: ParameterCache[torch.Tensor] = ParameterCache()

    def forward(
        self,
        sd_tokens: torch.Tensor | None,
        sd_mask: torch.Tensor | None,
        sat_feats: list[torch.Tensor] | None,
        sd_field: torch.Tensor | None = None,
    ) -> torch.Tensor:
        if sd_tokens is not None:
            b = sd_tokens.shape[0]
        else:
            assert sat_feats is not None, "BEV fusion needs SD tokens or satellite features"
            b = sat_feats[0].shape[0]
        use_sd = sd_tokens is not None and self.modality in ("both", "sd")
        use_sat = sat_feats is not None and self.modality in ("both", "sat")
        pad = None
        if use_sd:
            assert sd_mask is not None, "SD tokens come with their mask"
            pad = ~sd_mask
            pad[pad.all(dim=1), 0] = False
        if self.fast and not self.training:
            return self._in_chunks(b, sd_tokens if use_sd else None, pad, sat_feats if use_sat else None, sd_field)
        pos = self._positions()
        q = (self.query + pos).unsqueeze(0).expand(b, -1, -1)  # [B, H·W, D]
        if sd_field is not None:  # the explicit SD geometry of each cell (SDField), when enabled
            q = q + sd_field
        if use_sd:
            a, _ = self.sd_attn(q, sd_tokens, sd_tokens, key_padding_mask=pad, need_weights=False)
            q = self.norm1(q + a)
        if use_sat:
            q = self.norm2(q + self.sat_attn(q + pos, self.ref.unsqueeze(0).expand(b, -1, -1), sat_feats))
        q = self.norm3(q + self.ffn(q))
        return q.transpose(1, 2).reshape(b, -1, self.h, self.w)  # [B, D, H, W]

    def _positions(self) -> torch.Tensor:
        return self.pos(sinusoidal(self.ref * 2 - 1, POS_FREQS))

    def _in_chunks(
        self,
        b: int,
        sd_tokens: torch.Tensor | None,
        pad: torch.Tensor | None,
        sat_feats: list[torch.Tensor] | None,
        sd_field: torch.Tensor | None,
    ) -> torch.Tensor:
        """The same layer, in eval mode, over blocks of cells: every step is per cell (the keys, SD tokens and
        satellite maps, are shared), so a block's activations stay in the cache from the SD attention to the FFN.
        The result is ``[B, D, H, W]`` in channels-last memory order: the decoder's bilinear samples of all D
        channels at one location then read adjacent memory (3× faster than from the channel-major layout)."""
        mha = self.sd_attn
        d, heads = self.query.shape[1], mha.num_heads
        pos = self._pos_cache.get([self.pos.weight, self.pos.bias], self._positions)  # [H·W, D]
        base = self.query + pos
        w, bias = mha.in_proj_weight, mha.in_proj_bias
        split = lambda x: x.reshape(b, -1, heads, d // heads).transpose(1, 2)  # noqa: E731  [B, heads, L, dh]
        if sd_tokens is not None:
            assert pad is not None, "SD tokens come with their padding mask"
            kp = split(F.linear(sd_tokens, w[d : 2 * d], bias[d : 2 * d]))
            vp = split(F.linear(sd_tokens, w[2 * d :], bias[2 * d :]))
            keep = ~pad[:, None, None, :]
            if sd_field is None:  # the same query map for every frame: its projection is kept between calls
                params = [self.query, self.pos.weight, self.pos.bias, w, bias]
                q_proj = self._sd_query_cache.get(params, lambda: F.linear(base, w[:d], bias[:d]))  # [H·W, D]
        projected = self.sat_attn.project_values(sat_feats) if sat_feats is not None else None
        n = base.shape[0]
        out = base.new_empty(b, n, d)  # cell-major: the [B, D, H, W] result is a channels-last view of it
        step = max(64, CHUNK_TOKENS // b)
        for c0 in range(0, n, step):
            cells = slice(c0, min(c0 + step, n))
            q = base[cells].unsqueeze(0).expand(b, -1, -1)  # [B, n_c, D]
            if sd_field is not None:
                q = q + sd_field[:, cells]
            if sd_tokens is not None:
                qp = q_proj[cells].expand(b, -1, -1) if sd_field is None else F.linear(q, w[:d], bias[:d])
                a = F.scaled_dot_product_attention(split(qp), kp, vp, attn_mask=keep)
                q = self.norm1(q + mha.out_proj(a.transpose(1, 2).reshape(b, -1, d)))
            if projected is not None:
                refs = self.ref[cells].unsqueeze(0).expand(b, -1, -1)
                q = self.norm2(q + self.sat_attn.attend_projected(q + pos[cells], refs, projected))
            q = self.norm3(q + self.ffn(q))
            out[:, cells] = q
        return out.view(b, self.h, self.w, d).permute(0, 3, 1, 2)


def build_bev_fusion(cfg: ModelConfig) -> BEVFusion:
    return BEVFusion(
        d_model=cfg.d_model,
        n_heads=cfg.n_heads,
        bev_h=cfg.bev_h,
        bev_w=cfg.bev_w,
        n_levels=SAT_LEVELS,
        n_points=cfg.deform_points,
        ffn_dim=cfg.ffn_dim,
        dropout=cfg.dropout,
        modality=cfg.modality,
    )
