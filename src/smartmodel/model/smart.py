"""The SMART map-prior model (Ye et al., ICRA 2025), DETR-style.

    SD polylines ──► SDEncoder (+ SDField) ─┐
                                            ├─► BEVFusion (BEV query map: SD, then satellite) ─► LaneDecoder ─►
    satellite crop ─► ResNet (C3–C5) ─► 1×1 ┘                                              heads (+GCN)

Inputs: ``image [B, 3, H, W]`` (RGB in [0, 1], BEV convention), ``sd_points [B, M, 11, 2]`` (normalised to
[−1, 1] by the region half-extents), ``sd_attrs [B, M, 13]``, ``sd_mask [B, M]``; with ``num_proposals``
also the SD-baseline lanes ``proposals [B, K, 11, 3]`` (normalised), ``proposal_mask [B, K]``, ``proposal_conf [B, K]``.
Outputs: ``pred_logits [B, Q]``, ``pred_points [B, Q, 11, 3]`` (normalised), ``pred_topology [B, Q, Q]``
(logits), ``query_source [B, Q]`` (``QUERY_SOURCES``), ``bev [B, D, H_bev, W_bev]`` (the prior features), ``aux``
(the same keys for each earlier decoder layer).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import torch
from torch import nn

from smartdata.sd.encoding import NUM_ATTRIBUTES

from ..config import ModelConfig
from .bev_fusion import build_bev_fusion
from .dense_heads import DenseHeads
from .heads import LaneHeads
from .lane_decoder import build_lane_decoder
from .lane_tracing import TraceSettings, traced_proposals
from .resnet import BasicBlock, Bottleneck, ResNet
from .sd_encoder import SDEncoder
from .sd_field import SDField

QUERY_FREE, QUERY_SD, QUERY_TRACED = 0, 1, 2
QUERY_SOURCES = ("free", "sd", "traced")  # out["query_source"] indexes this

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class SMART(nn.Module):
    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        self.use_sd = cfg.modality in ("both", "sd")
        self.use_sat = cfg.modality in ("both", "sat")
        if self.use_sd:
            self.sd_encoder = SDEncoder(
                d_model=d,
                n_heads=cfg.n_heads,
                layers=cfg.sd_layers,
                num_points=cfg.num_points,
                num_attributes=NUM_ATTRIBUTES,
                ffn_dim=cfg.ffn_dim,
                dropout=cfg.dropout,
            )
            self.sd_field = SDField(d, NUM_ATTRIBUTES) if cfg.sd_field else None
        if self.use_sat:
            self.backbone = ResNet(cfg.backbone, cfg.backbone_width)
            self.input_proj = nn.ModuleList(
                nn.Sequential(nn.Conv2d(c, d, 1), nn.GroupNorm(min(32, d // 4), d)) for c in self.backbone.out_channels
            )
            if cfg.decoder_sat_levels:  # the finest stage too (stride 4), for the decoder's direct look at the image
                c1 = _stage1_channels(self.backbone)
                self.fine_proj = nn.Sequential(nn.Conv2d(c1, d, 1), nn.GroupNorm(min(32, d // 4), d))
            self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
            self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.fusion = build_bev_fusion(cfg)
        self.decoder = build_lane_decoder(cfg, self.use_sd, self.use_sat)
        self.heads = LaneHeads(d, cfg.num_points, cfg.gcn_layers, cfg.topo_dim)
        if cfg.dense_aux:  # on the stride-4 satellite features, else on the BEV map (SD only)
            self.dense_heads = DenseHeads(_stage1_channels(self.backbone) if self.use_sat else d)

    def bev_features(self, batch: Mapping[str, Any]) -> torch.Tensor:
        return self._encode(batch)[0]

    def _encode(self, batch: Mapping[str, Any]) -> tuple[torch.Tensor, list[torch.Tensor] | None, torch.Tensor | None]:
        """BEV features; when the decoder looks at the image directly, its finest satellite levels; with the dense
        heads on the image, their input (the stride-4 features)."""
        sd_tokens = sd_mask = sat = field = fine = dense_in = None
        if self.use_sd:
            sd_mask = batch["sd_mask"]
            sd_tokens = self.sd_encoder(batch["sd_points"], batch["sd_attrs"], sd_mask)  # [B, M, D]
            if self.sd_field is not None:
                field = self.sd_field(batch["sd_points"], batch["sd_attrs"], sd_mask, self.fusion.ref)  # [B, H·W, D]
        if self.use_sat:
            img = (batch["image"] - self.mean) / self.std
            feats = self.backbone.features(img)
            dense_in = feats[0] if self.cfg.dense_aux else None
            sat = [proj(f) for proj, f in zip(self.input_proj, feats[1:])]  # 3 × [B, D, h, w]
            if self.cfg.decoder_sat_levels:
                fine = ([self.fine_proj(feats[0])] + sat)[: self.cfg.decoder_sat_levels]
        return self.fusion(sd_tokens, sd_mask, sat, field), fine, dense_in  # [B, D, H_bev, W_bev], …

    def forward(self, batch: Mapping[str, Any]) -> dict:  # a Batch (contracts), or a dict with its keys
        bev, fine, dense_in = self._encode(batch)
        dense = None
        if self.cfg.dense_aux and (self.training or self.decoder.num_sat):
            dense = self.dense_heads(dense_in if self.use_sat else bev, self.cfg.dense_hw)
        proposals = {k: batch.get(k) for k in ("proposals", "proposal_mask", "proposal_conf", "proposal_topology")}
        if self.decoder.num_sat:  # lanes traced in the dense maps, after the SD proposals' slots
            settings = TraceSettings(axis_walk=self.cfg.trace_axis)
            assert dense is not None, "satellite proposals need the dense heads (dense_aux)"
            traced = traced_proposals(dense, self.decoder.num_sat, settings=settings)
            proposals = self._with_sat_proposals(proposals, traced)
        outs = self.decoder(
            bev,
            self.heads,
            self.cfg.refine_reference,
            proposals["proposals"],
            proposals["proposal_mask"],
            proposals["proposal_conf"],
            proposals["proposal_topology"],
            fine,
        )
        out = outs[-1]
        out["query_source"] = self._query_source(proposals.get("proposal_mask"), out["pred_logits"])
        out["aux"] = outs[:-1]  # earlier layers' predictions, for the auxiliary losses
        out["bev"] = bev
        if dense is not None and self.training:  # training signal only: not part of the prediction
            out["dense"] = dense
        return out

    def _query_source(self, proposal_mask: torch.Tensor | None, logits: torch.Tensor) -> torch.Tensor:
        """``[B, Q]`` int64: where each query started (``QUERY_SOURCES``): a free query, an SD proposal's slot, or
        a lane traced in the dense maps. An empty proposal slot is a free query."""
        source = torch.full(logits.shape, QUERY_FREE, dtype=torch.long, device=logits.device)
        n_sd, n = self.decoder.num_sd, self.decoder.num_proposals
        if proposal_mask is not None and n:
            filled = proposal_mask[:, :n].to(source.device)
            kind = torch.full((n,), QUERY_TRACED, dtype=torch.long, device=source.device)
            kind[:n_sd] = QUERY_SD
            source[:, :n] = torch.where(filled, kind.expand_as(filled), source[:, :n])
        return source

    def _with_sat_proposals(self, sd: dict, sat: dict) -> dict:
        """The decoder's proposal slots: the first ``num_sd`` SD proposals (when the SD modality is on), then the
        satellite ones; links only within each source."""
        n = self.decoder.num_sd
        if not n or sd["proposals"] is None:
            return sat
        b, k = sat["proposal_mask"].shape
        sd_mask = sd["proposal_mask"][:, :n]
        topo = sat["proposal_topology"].new_zeros(b, n + k, n + k)
        topo[:, :n, :n] = sd["proposal_topology"][:, :n, :n]
        topo[:, n:, n:] = sat["proposal_topology"]
        return {
            "proposals": torch.cat([sd["proposals"][:, :n], sat["proposals"]], dim=1),
            "proposal_mask": torch.cat([sd_mask, sat["proposal_mask"]], dim=1),
            "proposal_conf": torch.cat([sd["proposal_conf"][:, :n], sat["proposal_conf"]], dim=1),
            "proposal_topology": topo,
        }


def _stage1_channels(backbone: ResNet) -> int:
    """The channels of the backbone's stride-4 stage: the input of its last block."""
    return cast("BasicBlock | Bottleneck", backbone.layer1[-1]).conv1.in_channels
