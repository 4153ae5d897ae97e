"""``build(cfg) -> (model, criterion, postprocess)``, as in DETR."""

from __future__ import annotations

from ..config import ModelConfig
from .criterion import SetCriterion
from .postprocess import to_predictions
from .smart import SMART


def build(cfg: ModelConfig):
    criterion = SetCriterion(
        cfg.w_cls,
        cfg.w_pts,
        cfg.w_topo,
        cfg.aux_loss,
        cfg.quality_cls,
        cfg.w_dense,
        cfg.w_o2m,
        cfg.o2m_repeats,
        quality_scale_m=cfg.quality_scale_m,
        score_loss_gain=cfg.score_loss_gain,
    )
    return SMART(cfg), criterion, to_predictions
