"""Prediction heads: lane score, 11 × 3 points, pairwise topology (decomposed), and the TopoNet-style GCN.

* class: MLP → logit ``[B, Q]``;
* points: MLP → ``[B, Q, 11, 3]`` in normalised ego coordinates (sigmoid; x over [−50, 50], y over
  [−25, 25] with a 5 m margin, z over [−5, 5] m: ``smartmodel.data.point_norm``), as offsets (in logit space) from the
  query's base lane (see ``lane_decoder``);
* topology: logit_ij = MLP(ReLU(W_a a_i + W_b b_j)) — the first layer of the pair classifier is split
  into a "from" and a "to" projection and added by broadcasting (``[B, Q, 1, C] + [B, 1, Q, C]``), never
  materialising the concatenated ``[B, Q, Q, 2D]`` pair tensor; plus a learned term of the gap between
  lane i's end and lane j's start (``topo_geometry``);
* GCN (simplified, after TopoNet): q ← q + ReLU(W_s Â q + W_p Âᵀ q) with Â the row-normalised predicted
  successor probabilities.
"""

from __future__ import annotations

import math
from typing import cast

import torch
from torch import nn

from ..data.point_norm import denormalise_points

# normalisation range (``point_norm``): the region plus a 5 m margin, so points on its edge stay reachable by a sigmoid


def mlp(d_in: int, d_hidden: int, d_out: int, layers: int = 3) -> nn.Sequential:
    mods, d = [], d_in
    for _ in range(layers - 1):
        mods += [nn.Linear(d, d_hidden), nn.ReLU()]
        d = d_hidden
    mods.append(nn.Linear(d, d_out))
    return nn.Sequential(*mods)


class TopologyHead(nn.Module):
    """Without autograd (``fast``), the ``[B, Q, Q, C]`` pair tensor is built and reduced in blocks of about
    ``CHUNK_PAIRS`` pairs, small enough to stay in the cache (at Q = 200, C = 256 the whole tensor is 41 MB a frame,
    and every one of its four element-wise passes went through memory)."""

    CHUNK_PAIRS = 4096

    def __init__(self, d_model: int, hidden: int) -> None:
        super().__init__()
        self.fast = True
        self.w_a = nn.Linear(d_model, hidden)
        self.w_b = nn.Linear(d_model, hidden, bias=False)
        self.rest = nn.Sequential(nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        a = self.w_a(q).unsqueeze(2)  # [B, Q, 1, C]
        b = self.w_b(q).unsqueeze(1)  # [B, 1, Q, C]
        if self.fast and not torch.is_grad_enabled():
            return self._in_blocks(a, b)
        return self.rest(a + b).squeeze(-1)  # [B, Q, Q]

    def _in_blocks(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        hidden, last = self.rest[1], self.rest[3]
        bsz, nq = a.shape[0], a.shape[1]
        out = a.new_empty(bsz, nq, b.shape[2])
        rows = max(1, self.CHUNK_PAIRS // b.shape[2])
        for f in range(bsz):
            for i in range(0, nq, rows):
                x = torch.relu_(a[f, i : i + rows] + b[f])  # [r, Q, C]
                x = torch.relu_(hidden(x))
                out[f, i : i + rows] = last(x).squeeze(-1)
        return out


class SimpleGCN(nn.Module):
    def __init__(self, d_model: int) -> None:
        super().__init__()
        self.succ = nn.Linear(d_model, d_model)
        self.pred = nn.Linear(d_model, d_model)

    def forward(self, q: torch.Tensor, topo_logits: torch.Tensor) -> torch.Tensor:
        a = topo_logits.sigmoid()
        a = a / a.sum(-1, keepdim=True).clamp_min(1e-6)
        return q + torch.relu(self.succ(a @ q) + self.pred(a.transpose(1, 2) @ q))


class LaneHeads(nn.Module):
    def __init__(self, d_model: int, num_points: int, gcn_layers: int, topo_dim: int | None = None) -> None:
        super().__init__()
        self.num_points = num_points
        topo_dim = topo_dim or d_model
        self.topo_first = TopologyHead(d_model, topo_dim)
        self.gcn = nn.ModuleList(SimpleGCN(d_model) for _ in range(gcn_layers))
        self.cls = mlp(d_model, d_model, 1)
        self.pts = mlp(d_model, d_model, num_points * 3)
        self.topo = TopologyHead(d_model, topo_dim)
        self.topo_gap = nn.Linear(2, 1)
        self.topo_prior_weight = nn.Parameter(torch.tensor(2.0))
        with torch.no_grad():
            self.topo_gap.weight.copy_(torch.tensor([[3.0, 1.0]]))
            self.topo_gap.bias.zero_()
        prior = -math.log((1 - 0.01) / 0.01)  # focal-loss prior: start at p = 0.01 for lanes and edges
        for head in (self.cls[-1], self.topo.rest[-1], self.topo_first.rest[-1]):
            nn.init.constant_(cast(nn.Linear, head).bias, prior)  # each of these ends with a Linear
        last = cast(nn.Linear, self.pts[-1])
        nn.init.zeros_(last.weight)  # start from the base lanes exactly (an SD proposal is kept as is)
        nn.init.zeros_(last.bias)

    def forward(
        self,
        q: torch.Tensor,
        base_points: torch.Tensor | None = None,
        topology: bool = True,
        prior_topology: torch.Tensor | None = None,
    ) -> dict:
        """``base_points [B, Q, P, 3]`` (normalised): each query's base lane, from which the points are offsets in
        logit space. ``topology=False`` (intermediate decoder layers): scores and points only, no GCN, no pairs."""
        if topology:
            t = self.topo_first(q)
            for g in self.gcn:
                q = g(q, t)
        b, nq, _ = q.shape
        raw = self.pts(q).view(b, nq, self.num_points, 3)
        if base_points is not None:
            raw = raw + torch.logit(base_points.clamp(1e-3, 1 - 1e-3))
        pts = raw.sigmoid()
        out = {"pred_logits": self.cls(q).squeeze(-1), "pred_points": pts, "queries": q}
        if topology:
            out["pred_topology"] = self.topo(q) + self.topo_geometry(pts.detach())
            if (
                prior_topology is not None
            ):  # [B, Q, Q] links known in advance (SD proposals), weighted by a learned scalar
                out["pred_topology"] = out["pred_topology"] + self.topo_prior_weight * prior_topology
        return out

    def topo_geometry(self, points01: torch.Tensor) -> torch.Tensor:
        """Logit term from the gap between lane i's end and lane j's start (metres): a successor starts where its
        predecessor ends, so this is the strongest single cue; its weights are learned."""
        ends = denormalise_points(points01[:, :, -1, :2].contiguous())
        starts = denormalise_points(points01[:, :, 0, :2].contiguous())
        gap = torch.cdist(ends, starts, compute_mode="donot_use_mm_for_euclid_dist")  # [B, Q, Q], exact near 0
        return self.topo_gap(torch.stack([torch.exp(-gap / 1.0), torch.exp(-gap / 4.0)], dim=-1)).squeeze(-1)
