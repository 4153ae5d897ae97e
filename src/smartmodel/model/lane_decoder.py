"""Lane decoder: Q centerline queries, deformable-DETR decoder layers over the BEV features, with iterative
polyline refinement and per-layer predictions (the auxiliary losses of DETR).

Every query carries a *base lane* (normalised points ``[P, 3]``): the point head predicts offsets from it
(in logit space) and the deformable cross-attention samples the BEV map around k points spread along it.
Initially the base lane is
* for a **free query**: a point at its learned reference location (from its positional embedding);
* for an **SD proposal query** (the first ``num_proposals`` slots, when the SD modality is on): a lane
  guessed from the OSM roads by the SD baseline (``baselines.sd_baseline``), embedded into the query's
  content and position;
* for a **satellite proposal query** (up to ``sat_proposals`` slots after the SD ones, within the ``num_queries``,
  when the image is seen): a lane traced in the dense heads' maps (``lane_tracing``), embedded the same way
  with a source flag.
Slots without a proposal in a frame stay free queries.
After each layer the base lane becomes that layer's prediction (detached, as in Deformable DETR's box
refinement). Intermediate layers predict scores and points only; the pairwise topology head and the GCN
run on the last layer, where the SD baseline's links between proposals enter as a topology prior. With
``sat_levels`` each layer also samples the satellite pyramid directly (finest levels first, stride 4 and 8:
the 2 m BEV cells are too coarse for sub-metre lane positions). ``[B, D, H, W]`` → one heads-output dict
per layer (the last is the prediction).
"""

from __future__ import annotations

import torch
from torch import nn

from ..config import ModelConfig
from .deformable_attention import MSDeformAttn
from .positional import sinusoidal
from .reference_points import sampling_references, uv_to_points01

PROPOSAL_FREQS = 4


class DecoderLayer(nn.Module):
    def __init__(
        self, *, d_model: int, n_heads: int, n_points: int, ffn_dim: int, dropout: float, sat_levels: int = 0
    ) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d_model, n_heads, dropout, batch_first=True)
        self.cross = MSDeformAttn(d_model, n_heads, 1, n_points)
        self.sat_cross = MSDeformAttn(d_model, n_heads, sat_levels, n_points) if sat_levels else None
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(d_model), nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.norm_sat = nn.LayerNorm(d_model) if sat_levels else None
        self.ffn = nn.Sequential(
            nn.Linear(d_model, ffn_dim), nn.ReLU(), nn.Dropout(dropout), nn.Linear(ffn_dim, d_model)
        )

    def forward(
        self,
        q: torch.Tensor,
        pos: torch.Tensor,
        refs: torch.Tensor,
        bev: torch.Tensor,
        sat: list[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        a, _ = self.self_attn(q + pos, q + pos, q, need_weights=False)
        q = self.norm1(q + a)
        q = self.norm2(q + self.cross(q + pos, refs, [bev]))
        # the crop is aligned with the BEV grid: same references (sat_cross and norm_sat exist together)
        if self.sat_cross is not None and self.norm_sat is not None and sat is not None:
            q = self.norm_sat(q + self.sat_cross(q + pos, refs, sat))
        return self.norm3(q + self.ffn(q))


class LaneDecoder(nn.Module):
    def __init__(
        self,
        *,
        d_model: int,
        n_heads: int,
        num_queries: int,
        layers: int,
        n_points: int,
        ffn_dim: int,
        dropout: float,
        num_lane_points: int = 11,
        num_proposals: int = 0,
        sat_proposals: int = 0,
        sat_levels: int = 0,
    ) -> None:
        super().__init__()
        self.n_points, self.num_lane_points = n_points, num_lane_points
        self.num_sd = min(num_proposals, num_queries)
        self.num_sat = min(sat_proposals, num_queries - self.num_sd)  # the slots after the SD ones
        self.num_proposals = self.num_sd + self.num_sat
        self.query = nn.Embedding(num_queries, d_model)
        self.query_pos = nn.Embedding(num_queries, d_model)
        self.ref = nn.Linear(d_model, 2)
        self.layers = nn.ModuleList(
            DecoderLayer(
                d_model=d_model,
                n_heads=n_heads,
                n_points=n_points,
                ffn_dim=ffn_dim,
                dropout=dropout,
                sat_levels=sat_levels,
            )
            for _ in range(layers)
        )
        if self.num_proposals:
            in_dim = num_lane_points * 2 * 2 * PROPOSAL_FREQS + 1 + (1 if self.num_sat else 0)  # + source flag
            self.proposal_embed = nn.Sequential(nn.Linear(in_dim, d_model), nn.ReLU(), nn.Linear(d_model, 2 * d_model))

    def forward(
        self,
        bev: torch.Tensor,
        heads: nn.Module,
        refine: bool = True,
        proposals: torch.Tensor | None = None,
        proposal_mask: torch.Tensor | None = None,
        proposal_conf: torch.Tensor | None = None,
        proposal_topology: torch.Tensor | None = None,
        sat: list[torch.Tensor] | None = None,
    ) -> list[dict]:
        b = bev.shape[0]
        nq = self.query.weight.shape[0]
        prior = None
        q = self.query.weight.unsqueeze(0).expand(b, -1, -1)
        pos = self.query_pos.weight.unsqueeze(0).expand(b, -1, -1)
        base = uv_to_points01(self.ref(pos).sigmoid(), self.num_lane_points)  # [B, Q, P, 3]
        if self.num_proposals and proposals is not None:
            assert proposal_mask is not None, "proposals come with their mask"
            n = self.num_proposals
            prop, m = proposals[:, :n], proposal_mask[:, :n, None]
            conf = proposal_conf[:, :n, None] if proposal_conf is not None else m.float()
            feats = [sinusoidal(prop[..., :2] * 2 - 1, PROPOSAL_FREQS).flatten(2), conf]
            if self.num_sat:  # 0 for an SD proposal slot, 1 for a satellite one
                feats.append((torch.arange(n, device=prop.device) >= self.num_sd).to(conf).expand(b, n)[..., None])
            e_q, e_pos = self.proposal_embed(torch.cat(feats, dim=-1)).chunk(2, dim=-1)
            q = torch.cat([torch.where(m, q[:, :n] + e_q, q[:, :n]), q[:, n:]], dim=1)
            pos = torch.cat([torch.where(m, pos[:, :n] + e_pos, pos[:, :n]), pos[:, n:]], dim=1)
            base = torch.cat([torch.where(m[..., None], prop, base[:, :n]), base[:, n:]], dim=1)
            if proposal_topology is not None:  # the proposals' own links between their lanes, as a topology prior
                prior = bev.new_zeros(b, nq, nq)
                mm = proposal_mask[:, :n].float()
                prior[:, :n, :n] = proposal_topology[:, :n, :n] * mm[:, :, None] * mm[:, None, :]
        if sat is not None and any(getattr(layer.sat_cross, "fast", False) for layer in self.layers):
            sat = [s.contiguous(memory_format=torch.channels_last) for s in sat]  # once for all layers' samples
        outs = []
        for k, layer in enumerate(self.layers):
            q = layer(q, pos, sampling_references(base, self.n_points), bev, sat)
            out = heads(q, base, topology=k == len(self.layers) - 1, prior_topology=prior)
            out["base_points"] = base
            outs.append(out)
            if refine:
                base = out["pred_points"].detach()
        return outs


def build_lane_decoder(cfg: ModelConfig, use_sd: bool, use_sat: bool) -> LaneDecoder:
    """The decoder of ``cfg``: SD proposal queries only with the SD modality; satellite levels and satellite proposal
    queries only with the image."""
    return LaneDecoder(
        d_model=cfg.d_model,
        n_heads=cfg.n_heads,
        num_queries=cfg.num_queries,
        layers=cfg.decoder_layers,
        n_points=cfg.deform_points,
        ffn_dim=cfg.ffn_dim,
        dropout=cfg.dropout,
        num_lane_points=cfg.num_points,
        num_proposals=cfg.num_proposals if use_sd else 0,
        sat_proposals=cfg.sat_proposals if use_sat else 0,
        sat_levels=cfg.decoder_sat_levels if use_sat else 0,
    )
