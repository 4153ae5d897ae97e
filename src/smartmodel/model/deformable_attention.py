"""Multi-scale deformable attention in pure PyTorch (``grid_sample``), after Deformable DETR.

For query q with reference point r ∈ [0, 1]² and value maps V_l (levels l), heads h, points k:

    out(q) = W_o Σ_h [ Σ_l Σ_k A_{hlk}(q) · (W_v^h V_l + b_v^h)( r + Δ_{hlk}(q) / (W_l, H_l) ) ]

with offsets Δ and weights A (softmax over l, k) predicted from q, and (·)(x) bilinear samples (zero outside).
Shapes: query ``[B, Q, D]``, reference ``[B, Q, 2]`` (or ``[B, Q, k, 2]``: one reference per sampling
point, e.g. spread along a lane), values ``[B, D, H_l, W_l]`` → ``[B, Q, D]``.

Two orders of the same sum (``fast``, the default, picks per call; ``fast = False`` is the original implementation):
* **project, then sample** (the slow path): W_v over every value cell, then ``grid_sample`` per head — the cheaper
  one when the maps are small and the queries many (BEV fusion: 20,000 queries into a 2,600-cell pyramid);
* **sample, then project**: sampling is linear, so (W_v V + b_v)(x) = W_v V(x) + b_v · 1(x), with 1(x) the bilinear
  weight that falls inside the map; the D-channel map is sampled at the h·Q·k points and W_v applied to the
  h·Q weighted sums only — far cheaper when there are more cells than samples (the lane decoder: 200 queries into
  the 20,000-cell BEV map, where projecting the whole map took most of the decoder's time, again in every layer).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class MSDeformAttn(nn.Module):
    def __init__(self, d_model: int, n_heads: int, n_levels: int, n_points: int) -> None:
        super().__init__()
        self.h, self.l, self.k = n_heads, n_levels, n_points
        self.fast = True  # False: always project, then sample (the slow path's order)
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
        if not self.fast:
            return self._slow_path(query, reference, values)
        b, q, _ = query.shape
        cells = sum(v.shape[-2] * v.shape[-1] for v in values)
        att, loc = self._weights_and_locations(query, reference, values)
        if cells > len(values) * self.h * q * self.k:
            return self._sample_then_project(query, att, loc, values)
        return self._sample_projected(query, att, loc, self.project_values(values))

    def project_values(self, values: list[torch.Tensor]) -> list[torch.Tensor]:
        """W_v V_l + b_v per level, split by head: ``[B·h, dh, H_l, W_l]``. It does not depend on the queries, so a
        caller that attends in chunks of queries (``BEVFusion``) projects once and calls ``attend_projected``."""
        out = []
        for v in values:
            b, d, hl, wl = v.shape
            val = self.value_proj(v.flatten(2).transpose(1, 2))  # [B, H·W, D]
            out.append(val.transpose(1, 2).reshape(b * self.h, d // self.h, hl, wl))
        return out

    def attend_projected(
        self, query: torch.Tensor, reference: torch.Tensor, projected: list[torch.Tensor]
    ) -> torch.Tensor:
        """``forward`` with values already through ``project_values`` (project, then sample)."""
        att, loc = self._weights_and_locations(query, reference, projected)
        return self._sample_projected(query, att, loc, projected)

    def _weights_and_locations(
        self, query: torch.Tensor, reference: torch.Tensor, values: list[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """A ``[B, Q, h, l, k]`` (softmax written out: over 12 values ``Tensor.softmax`` is 6× slower) and the
        sampling locations in ``grid_sample``'s [−1, 1]², ``[B, Q, h, l, k, 2]``, for all levels in one pass."""
        b, q, _ = query.shape
        logits = self.weights(query).view(b, q, self.h, self.l * self.k)
        e = (logits - logits.amax(-1, keepdim=True)).exp()
        att = (e / e.sum(-1, keepdim=True)).view(b, q, self.h, self.l, self.k)
        off = self.offsets(query).view(b, q, self.h, self.l, self.k, 2)
        two_over_size = torch.tensor(
            [[2.0 / v.shape[-1], 2.0 / v.shape[-2]] for v in values], dtype=off.dtype, device=off.device
        )[:, None, :]  # [l, 1, 2]
        r = reference[:, :, None, None, None, :] if reference.dim() == 3 else reference[:, :, None, None, :, :]
        return att, (2 * r - 1) + off * two_over_size

    def _slow_path(self, query: torch.Tensor, reference: torch.Tensor, values: list[torch.Tensor]) -> torch.Tensor:
        """Project, then sample, with the points as the innermost axis (the original implementation)."""
        b, q, d = query.shape
        dh = d // self.h
        off = self.offsets(query).view(b, q, self.h, self.l, self.k, 2)
        att = self.weights(query).view(b, q, self.h, self.l * self.k).softmax(-1).view(b, q, self.h, self.l, self.k)
        r = reference[:, :, None, None, :] if reference.dim() == 3 else reference[:, :, None, :, :]  # [B, Q, 1, 1|k, 2]
        out = query.new_zeros(b, self.h, dh, q)
        for lvl, v in enumerate(values):
            _, _, hl, wl = v.shape
            val = self.value_proj(v.flatten(2).transpose(1, 2)).transpose(1, 2).reshape(b * self.h, dh, hl, wl)
            scale = torch.tensor([wl, hl], dtype=query.dtype, device=query.device)
            loc = r + off[:, :, :, lvl] / scale  # [B, Q, h, k, 2] in [0, 1]
            grid = (2 * loc - 1).permute(0, 2, 1, 3, 4).reshape(b * self.h, q, self.k, 2)
            sampled = F.grid_sample(
                val, grid, mode="bilinear", padding_mode="zeros", align_corners=False
            )  # [B·h, dh, Q, k]
            w = att[:, :, :, lvl].permute(0, 2, 1, 3).reshape(b * self.h, 1, q, self.k)
            out = out + (sampled * w).sum(-1).view(b, self.h, dh, q)
        return self.out_proj(out.reshape(b, d, q).transpose(1, 2))

    def _sample_projected(
        self, query: torch.Tensor, att: torch.Tensor, loc: torch.Tensor, projected: list[torch.Tensor]
    ) -> torch.Tensor:
        """The slow path's order with the points as the outer axis of the samples (``[·, C, k, Q]``), so that the sum
        over them adds k contiguous planes instead of reducing a stride-k axis of 4."""
        b, q, d = query.shape
        dh = d // self.h
        out = query.new_zeros(b * self.h, dh, q)
        for lvl, val in enumerate(projected):
            grid = loc[:, :, :, lvl].permute(0, 2, 3, 1, 4).reshape(b * self.h, self.k, q, 2)
            sampled = F.grid_sample(
                val, grid, mode="bilinear", padding_mode="zeros", align_corners=False
            )  # [B·h, dh, k, Q]
            w = att[:, :, :, lvl].permute(0, 2, 3, 1).reshape(b * self.h, 1, self.k, q)
            for j in range(self.k):
                out.addcmul_(sampled[:, :, j], w[:, :, j])
        return self.out_proj(out.view(b, d, q).transpose(1, 2))

    def _sample_then_project(
        self, query: torch.Tensor, att: torch.Tensor, loc: torch.Tensor, values: list[torch.Tensor]
    ) -> torch.Tensor:
        b, q, d = query.shape
        dh = d // self.h
        acc = query.new_zeros(b, d, self.h * q)  # Σ_l Σ_k A · V_l(x): the raw D channels, per head and query
        inside = query.new_zeros(b, 1, self.h * q)  # Σ_l Σ_k A · 1(x)
        for lvl, v in enumerate(values):
            grid = loc[:, :, :, lvl].permute(0, 3, 2, 1, 4).reshape(b, self.k, self.h * q, 2)
            w = att[:, :, :, lvl].permute(0, 3, 2, 1).reshape(b, 1, self.k, self.h * q)
            sampled = F.grid_sample(
                v, grid, mode="bilinear", padding_mode="zeros", align_corners=False
            )  # [B, D, k, h·Q]
            ones = v.new_ones(b, 1, *v.shape[-2:])
            weight = F.grid_sample(ones, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
            for j in range(self.k):
                acc.addcmul_(sampled[:, :, j], w[:, :, j])
                inside.addcmul_(weight[:, :, j], w[:, :, j])
        w_v = self.value_proj.weight.view(self.h, dh, d)  # head h's rows of W_v: [dh, D]
        heads = torch.einsum("bchq,hec->bqhe", acc.view(b, d, self.h, q), w_v)  # [B, Q, h, dh]
        heads = heads + inside.view(b, self.h, q).transpose(1, 2)[..., None] * self.value_proj.bias.view(self.h, dh)
        return self.out_proj(heads.reshape(b, q, d))
