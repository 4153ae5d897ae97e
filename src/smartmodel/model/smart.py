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

import torch
import torch.nn.functional as F
from torch import nn

from smartdata.sd.encoding import NUM_ATTRIBUTES

from ..config import ModelConfig
from .bev_fusion import build_bev_fusion
from .dense_heads import DenseHeads
from .field_refine import refine_lanes
from .field_rescore import field_quality, rescored_logits
from .heads import LaneHeads
from .junction_connectors import ConnectorSettings
from .lane_decoder import build_lane_decoder
from .lane_tracing import TraceSettings, traced_proposals
from .resnet import ResNet
from .sd_encoder import SDEncoder
from .sd_field import SDField
from .sd_gap_fill import covered_m, gap_fill_mask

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
                c1 = self.backbone.layer1[-1].conv1.in_channels
                self.fine_proj = nn.Sequential(nn.Conv2d(c1, d, 1), nn.GroupNorm(min(32, d // 4), d))
            self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
            self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.fusion = build_bev_fusion(cfg)
        self.decoder = build_lane_decoder(cfg, self.use_sd, self.use_sat)
        self.heads = LaneHeads(d, cfg.num_points, cfg.gcn_layers, cfg.topo_dim)
        if cfg.dense_aux:  # on the satellite features (stride 4 or 2), else on the BEV map (SD only)
            self.dense_heads = self._build_dense_heads(cfg, d)

    def _build_dense_heads(self, cfg: ModelConfig, d: int) -> DenseHeads:
        if not self.use_sat:
            return DenseHeads(d)
        c1 = self.backbone.layer1[-1].conv1.in_channels
        if cfg.dense_stride == 2:  # stem + layer1 + layer2, reduced to 32 channels first (4× the cells of stride 4)
            return DenseHeads(cfg.backbone_width + c1 + self.backbone.out_channels[0], hidden=32, reduce=True)
        return DenseHeads(c1)

    def _dense_input(self, feats: list[torch.Tensor]) -> torch.Tensor:
        """The dense heads' input from the backbone's features (``with_stem`` when ``dense_stride`` is 2)."""
        if self.cfg.dense_stride == 4:
            return feats[0]
        s0 = feats[0]
        up = [F.interpolate(f, size=s0.shape[-2:], mode="bilinear", align_corners=False) for f in feats[1:3]]
        return torch.cat([s0] + up, dim=1)

    def bev_features(self, batch: dict) -> torch.Tensor:
        return self._encode(batch)[0]

    def _encode(self, batch: dict) -> tuple[torch.Tensor, list[torch.Tensor] | None, torch.Tensor | None]:
        """BEV features; when the decoder looks at the image directly, its finest satellite levels; with the dense
        heads on the image, their input (``_dense_input``)."""
        sd_tokens = sd_mask = sat = field = fine = dense_in = None
        if self.use_sd:
            sd_mask = batch["sd_mask"]
            sd_tokens = self.sd_encoder(batch["sd_points"], batch["sd_attrs"], sd_mask)  # [B, M, D]
            if self.sd_field is not None:
                field = self.sd_field(batch["sd_points"], batch["sd_attrs"], sd_mask, self.fusion.ref)  # [B, H·W, D]
        if self.use_sat:
            img = (batch["image"] - self.mean) / self.std
            with_stem = self.cfg.dense_aux and self.cfg.dense_stride == 2
            feats = self.backbone.features(img, with_stem=with_stem)
            dense_in = self._dense_input(feats) if self.cfg.dense_aux else None
            feats = feats[1:] if with_stem else feats
            sat = [proj(f) for proj, f in zip(self.input_proj, feats[1:])]  # 3 × [B, D, h, w]
            if self.cfg.decoder_sat_levels:
                fine = ([self.fine_proj(feats[0])] + sat)[: self.cfg.decoder_sat_levels]
        return self.fusion(sd_tokens, sd_mask, sat, field), fine, dense_in  # [B, D, H_bev, W_bev], …

    def forward(self, batch: dict) -> dict:
        bev, fine, dense_in = self._encode(batch)
        dense = None
        if self.cfg.dense_aux and (self.training or self.decoder.num_sat or self.predicts_from_fields):
            dense = self.dense_heads(dense_in if self.use_sat else bev, self.cfg.dense_hw)
        proposals = {k: batch.get(k) for k in ("proposals", "proposal_mask", "proposal_conf", "proposal_topology")}
        if self.decoder.num_sat:  # lanes traced in the dense fields, after the SD proposals' slots
            connectors = ConnectorSettings() if self.cfg.sat_connectors else None
            settings = TraceSettings(axis_walk=self.cfg.trace_axis)
            traced = traced_proposals(dense, self.decoder.num_sat, settings=settings, connectors=connectors)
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
        if self.cfg.field_refine and not self.training:  # predictions only: the loss sees the decoder's own lanes
            out["pred_points"] = refine_lanes(out["pred_points"], dense)
        if self.cfg.field_rescore and not self.training:
            quality = field_quality(out["pred_points"], dense)
            out["pred_logits"] = rescored_logits(out["pred_logits"], quality, self.cfg.field_rescore)
        out["aux"] = outs[:-1]  # earlier layers' predictions, for the auxiliary losses
        out["bev"] = bev
        if dense is not None and self.training:  # training signal only: not part of the prediction
            out["dense"] = dense
        return out

    def _query_source(self, proposal_mask: torch.Tensor | None, logits: torch.Tensor) -> torch.Tensor:
        """``[B, Q]`` int64: where each query started (``QUERY_SOURCES``): a free query, an SD proposal's slot, or
        a lane traced in the dense fields. An empty proposal slot is a free query."""
        source = torch.full(logits.shape, QUERY_FREE, dtype=torch.long, device=logits.device)
        n_sd, n = self.decoder.num_sd, self.decoder.num_proposals
        if proposal_mask is not None and n:
            filled = proposal_mask[:, :n].to(source.device)
            kind = torch.full((n,), QUERY_TRACED, dtype=torch.long, device=source.device)
            kind[:n_sd] = QUERY_SD
            source[:, :n] = torch.where(filled, kind.expand_as(filled), source[:, :n])
        return source

    @property
    def predicts_from_fields(self) -> bool:
        """Whether the prediction reads the dense fields (``field_refine``, ``field_rescore``)."""
        return self.cfg.field_refine or bool(self.cfg.field_rescore)

    def _with_sat_proposals(self, sd: dict, sat: dict) -> dict:
        """The decoder's proposal slots: the first ``num_sd`` SD proposals (when the SD modality is on), then the
        satellite ones; links only within each source."""
        n = self.decoder.num_sd
        if not n or sd["proposals"] is None:
            return sat
        b, k = sat["proposal_mask"].shape
        sd_mask = sd["proposal_mask"][:, :n]
        if self.cfg.sd_gap_fill_m:  # the image's lanes first; OSM proposals only where nothing was traced
            covered = covered_m(sd["proposals"][:, :n], sat["proposals"], sat["proposal_mask"])
            sd_mask = gap_fill_mask(sd_mask, covered, self.cfg.sd_gap_fill_m)
        topo = sat["proposal_topology"].new_zeros(b, n + k, n + k)
        topo[:, :n, :n] = sd["proposal_topology"][:, :n, :n]
        topo[:, n:, n:] = sat["proposal_topology"]
        return {
            "proposals": torch.cat([sd["proposals"][:, :n], sat["proposals"]], dim=1),
            "proposal_mask": torch.cat([sd_mask, sat["proposal_mask"]], dim=1),
            "proposal_conf": torch.cat([sd["proposal_conf"][:, :n], sat["proposal_conf"]], dim=1),
            "proposal_topology": topo,
        }
