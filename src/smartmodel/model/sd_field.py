"""SD geometry field: what each BEV cell sees of its nearest SD roads, as explicit geometry.

The paper's SD branch (token cross-attention) has to learn "this cell is 5 m right of that polyline" from
sinusoidal embeddings; this field gives it directly and makes SD-conditioned training converge far faster
on small budgets. For every BEV cell centre c and the K nearest valid polylines (nearest segment):

    [ exp(−d / 5 m), clip(s / 10 m, ±2), t_x, t_y, 1, α ]   (18 values per polyline, K = 2)

with d the distance to the polyline, s the signed lateral offset (positive left of its direction of
digitisation, which for one-way roads is the travel direction), t its unit tangent there, and α its
13-d attribute vector (class, lanes, oneway). An MLP maps the K·18 values to D, added to the BEV queries.
Inputs are data, so the geometry is computed without gradients, in chunks of cells to bound memory, and over
the batch's valid polylines only (``compact``: a frame has about 5 of its 64 slots filled; the empty ones cannot be
among the K nearest, so the field is the same, 18× faster for ``smart_small``: benchmarks/bench_sd_field.py).
``points [B, M, P, 2]`` (normalised by the half-extents 50 m, 25 m), ``attrs [B, M, A]``, ``mask [B, M]``,
cell centres ``[N, 2]`` (BEV convention, [0, 1]²) → ``[B, N, D]``.
"""

from __future__ import annotations

import torch
from torch import nn

from smartdata.geometry.region import DEFAULT_REGION

from .reference_points import LENGTH_M, WIDTH_M, X_MAX_M, Y_MAX_M

HALF_EXTENT_M = DEFAULT_REGION.half_extent_m  # (x, y): SD points are normalised by these

K_NEAREST = 2
PER_POLYLINE = 5  # exp(−d/5), lateral, t_x, t_y, valid
CHUNK_CELLS = 2048


@torch.no_grad()
def sd_geometry(
    points_norm: torch.Tensor,
    attrs: torch.Tensor,
    mask: torch.Tensor,
    cells01: torch.Tensor,
    k: int = K_NEAREST,
    compact: bool = True,
) -> torch.Tensor:
    """The raw field ``[B, N, k · (5 + A)]`` (see the module docstring); ``compact = False`` computes every slot
    (the slow path for tests and benchmarks/bench_sd_field.py)."""
    if compact:
        points_norm, attrs, mask = valid_polylines_first(points_norm, attrs, mask, k)
    b, m, _, _ = points_norm.shape
    a_dim = attrs.shape[-1]
    pts = points_norm * points_norm.new_tensor(HALF_EXTENT_M)  # ego metres
    seg_a, seg_b = pts[:, :, :-1], pts[:, :, 1:]  # [B, M, S, 2]
    seg = seg_b - seg_a
    seg_len2 = (seg**2).sum(-1).clamp_min(1e-6)
    tang_flat = (seg / seg_len2.sqrt()[..., None]).reshape(b, -1, 2)  # unit tangents [B, M·S, 2]
    start_flat = seg_a.reshape(b, -1, 2)  # segment starts [B, M·S, 2]
    cells = torch.stack([X_MAX_M - LENGTH_M * cells01[:, 1], Y_MAX_M - WIDTH_M * cells01[:, 0]], dim=-1).to(
        pts
    )  # [N, 2] m
    k = min(k, m)
    out = []
    for c0 in range(0, len(cells), CHUNK_CELLS):
        c = cells[c0 : c0 + CHUNK_CELLS]  # [n, 2]
        rel = c[None, None, None] - seg_a[:, :, :, None]  # [B, M, S, n, 2]
        t = ((rel * seg[:, :, :, None]).sum(-1) / seg_len2[..., None]).clamp(0, 1)  # [B, M, S, n]
        near = seg_a[:, :, :, None] + t[..., None] * seg[:, :, :, None]
        d2 = ((c[None, None, None] - near) ** 2).sum(-1)  # [B, M, S, n]
        d2_poly, s_idx = d2.min(dim=2)  # [B, M, n]
        d2_poly = d2_poly.masked_fill(~mask[:, :, None], float("inf"))
        d2_k, m_idx = d2_poly.sort(dim=1, stable=True)  # ties (a road drawn twice): the lower slot first
        d2_k, m_idx = d2_k[:, :k], m_idx[:, :k]  # [B, k, n]
        s_k = s_idx.gather(1, m_idx)  # [B, k, n]
        flat = (m_idx * seg.shape[2] + s_k).reshape(b, -1, 1).expand(-1, -1, 2)  # index into M·S
        tan_k = tang_flat.gather(1, flat).view(b, k, -1, 2)
        a_k = start_flat.gather(1, flat).view(b, k, -1, 2)
        rel_k = c[None, None] - a_k
        lateral = tan_k[..., 0] * rel_k[..., 1] - tan_k[..., 1] * rel_k[..., 0]  # cross(t, c − a): + left
        valid = torch.isfinite(d2_k)
        dist = d2_k.clamp_max(1e6).sqrt()
        geo = torch.stack(
            [torch.exp(-dist / 5.0), (lateral / 10.0).clamp(-2, 2), tan_k[..., 0], tan_k[..., 1], valid.float()], dim=-1
        )
        geo = geo * valid[..., None]
        att = attrs.gather(1, m_idx.reshape(b, -1, 1).expand(-1, -1, a_dim)).view(b, k, -1, a_dim) * valid[..., None]
        out.append(torch.cat([geo, att], dim=-1).permute(0, 2, 1, 3).reshape(b, len(c), -1))  # [B, n, k·(5+A)]
    return torch.cat(out, dim=1)


def valid_polylines_first(
    points_norm: torch.Tensor, attrs: torch.Tensor, mask: torch.Tensor, k: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The slots cut to the most valid polylines of any frame in the batch (at least ``k``), each frame's valid ones
    first in their own order."""
    keep = max(int(mask.sum(1).max()), k) if mask.numel() else k
    if keep >= mask.shape[1]:
        return points_norm, attrs, mask
    order = torch.argsort((~mask).to(torch.int8), dim=1, stable=True)[:, :keep]  # [B, keep]
    pts = points_norm.gather(1, order[:, :, None, None].expand(-1, -1, *points_norm.shape[2:]))
    att = attrs.gather(1, order[:, :, None].expand(-1, -1, attrs.shape[-1]))
    return pts, att, mask.gather(1, order)


class SDField(nn.Module):
    def __init__(self, d_model: int, num_attributes: int, k: int = K_NEAREST) -> None:
        super().__init__()
        self.k = k
        self.mlp = nn.Sequential(
            nn.Linear(k * (PER_POLYLINE + num_attributes), d_model), nn.ReLU(), nn.Linear(d_model, d_model)
        )

    def forward(
        self, points_norm: torch.Tensor, attrs: torch.Tensor, mask: torch.Tensor, cells01: torch.Tensor
    ) -> torch.Tensor:
        return self.mlp(sd_geometry(points_norm, attrs, mask, cells01, self.k))
