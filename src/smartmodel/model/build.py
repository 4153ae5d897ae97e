"""``build(cfg) -> (model, criterion, postprocess)``, as in DETR."""

from __future__ import annotations

from collections.abc import Callable

from ..config import ModelConfig
from .criterion import SetCriterion
from .postprocess.predictions import to_predictions
from .smart import SMART


def build(cfg: ModelConfig) -> tuple[SMART, SetCriterion, Callable[..., dict]]:
    criterion = SetCriterion(
        {"loss_cls": cfg.w_cls, "loss_pts": cfg.w_pts, "loss_topo": cfg.w_topo, "loss_dense": cfg.w_dense},
        aux_loss=cfg.aux_loss,
        quality_cls=cfg.quality_cls,
        quality_scale_m=cfg.quality_scale_m,
        score_loss_gain=cfg.score_loss_gain,
    )
    return SMART(cfg), criterion, to_predictions
