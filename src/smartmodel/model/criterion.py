"""Training losses after matching: quality focal loss for lane scores, L1 for points, focal loss for topology.

L = g · w_cls · QFL(logits, y) / N + w_pts · Σ_matched mean|P − G|₁ / N + w_topo · FL(T, A*) / N
where y is the *quality* of each matched query's lane, y = exp(−d / s) with d the largest point-to-point
distance (metres) to its GT lane and s = ``quality_scale_m`` (2 m; at 1 m a lane 1.5 m off targets 0.22, not
0.47), and 0 for unmatched queries; QFL(x, y) = |y − σ(x)|² · BCE(x, y) (Li et al., Generalized Focal Loss).
DET_l is an AP over Fréchet thresholds of 1–3 m ranked by confidence, so the score must say how *close* a lane
is, not only that a GT lane was assigned to it (``quality_cls=False`` falls back to the binary focal loss of
DETR-style models). g = ``score_loss_gain`` (1) raises the score loss alone: the Hungarian cost keeps w_cls, so
the matching does not lean further on the scores.
A*_{ik} = A[m(i), m(k)] for matched pairs (0 elsewhere) and N = max(1, #GT).
With ``aux_loss`` the same loss, matched anew, is added for every earlier decoder layer's prediction
(``outputs["aux"]``, scores and points only), as in DETR; the reported components are those of the last layer.
With ``dense_aux`` the dense heads' loss (``dense_heads.dense_loss``: heatmap, direction, offset) is added with
weight ``w_dense`` (``weight_dict["loss_dense"]``).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import nn

from ..data.point_norm import denormalise_points
from ..errors import ModelConfigError
from .dense_heads import dense_loss
from .matcher import hungarian_match


def quality_focal(logits: torch.Tensor, quality: torch.Tensor, beta: float = 2.0) -> torch.Tensor:
    ce = F.binary_cross_entropy_with_logits(logits, quality, reduction="none")
    return ((quality - logits.sigmoid()).abs() ** beta * ce).sum()


def match_quality(pred01: torch.Tensor, gt01: torch.Tensor, scale_m: float = 2.0) -> torch.Tensor:
    """``[K, P, 3]`` matched normalised lanes → quality exp(−max_k ‖p_k − g_k‖ / scale) ∈ (0, 1], no gradient."""
    d = (denormalise_points(pred01.detach()) - denormalise_points(gt01)).norm(dim=-1).amax(dim=-1)
    return torch.exp(-d / scale_m)


def sigmoid_focal(logits: torch.Tensor, targets: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    p = logits.sigmoid()
    ce = F.binary_cross_entropy_with_logits(logits, targets, reduction="none")
    p_t = p * targets + (1 - p) * (1 - targets)
    a_t = alpha * targets + (1 - alpha) * (1 - targets)
    return (a_t * (1 - p_t) ** gamma * ce).sum()


LOSS_WEIGHT_KEYS = ("loss_cls", "loss_pts", "loss_topo", "loss_dense")  # the weighted components, as reported


class SetCriterion(nn.Module):
    """``weight_dict`` weighs each reported component in the total (as DETR's ``SetCriterion`` does): every key of
    ``LOSS_WEIGHT_KEYS`` and no other; ``loss_cls`` and ``loss_pts`` also weigh the Hungarian matching cost."""

    def __init__(
        self,
        weight_dict: Mapping[str, float],
        *,
        aux_loss: bool = True,
        quality_cls: bool = True,
        quality_scale_m: float = 2.0,
        score_loss_gain: float = 1.0,
    ) -> None:
        super().__init__()
        if set(weight_dict) != set(LOSS_WEIGHT_KEYS):
            raise ModelConfigError(
                f"SetCriterion's weight_dict needs exactly the keys {', '.join(LOSS_WEIGHT_KEYS)}; "
                f"got {', '.join(sorted(weight_dict)) or 'none'}"
            )
        self.weight_dict = {k: float(weight_dict[k]) for k in LOSS_WEIGHT_KEYS}
        self.quality_scale_m, self.score_loss_gain = quality_scale_m, score_loss_gain
        self.aux_loss, self.quality_cls = aux_loss, quality_cls

    def forward(self, outputs: dict, targets: list[dict]) -> dict:
        losses = self.layer_loss(outputs, targets)
        if self.aux_loss:
            for aux in outputs.get("aux", []):
                losses["loss"] = losses["loss"] + self.layer_loss(aux, targets)["loss"]
        if "dense" in outputs and targets and "dense" in targets[0]:
            dense = dense_loss(outputs["dense"], targets)
            losses["loss"] = losses["loss"] + self.weight_dict["loss_dense"] * sum(dense.values())
            losses.update({k: v.detach() for k, v in dense.items()})
        return losses

    def layer_loss(self, outputs: dict, targets: list[dict]) -> dict:
        logits, points, topo = outputs["pred_logits"], outputs["pred_points"], outputs.get("pred_topology")
        gts = [t["points"] for t in targets]
        w = self.weight_dict
        matches = hungarian_match(logits, points, gts, w["loss_cls"], w["loss_pts"])
        n_gt = max(1, sum(len(g) for g in gts))
        cls_t = torch.zeros_like(logits)
        topo_t = torch.zeros_like(topo) if topo is not None else None
        l_pts = logits.new_zeros(())
        for b, (qi, gj) in enumerate(matches):
            if len(qi) == 0:
                continue
            cls_t[b, qi] = match_quality(points[b, qi], gts[b][gj], self.quality_scale_m) if self.quality_cls else 1.0
            l_pts = l_pts + (points[b, qi] - gts[b][gj]).abs().mean(dim=(1, 2)).sum()
            if topo is not None and topo_t is not None:  # both or neither
                adj = targets[b]["topology"].to(topo)
                topo_t[b][qi[:, None], qi[None, :]] = adj[gj[:, None], gj[None, :]]
        l_cls = (quality_focal(logits, cls_t) if self.quality_cls else sigmoid_focal(logits, cls_t)) / n_gt
        l_topo = sigmoid_focal(topo, topo_t) / n_gt if topo is not None and topo_t is not None else logits.new_zeros(())
        loss = self.score_loss_gain * w["loss_cls"] * l_cls + w["loss_pts"] * l_pts / n_gt + w["loss_topo"] * l_topo
        return {
            "loss": loss,
            "loss_cls": l_cls.detach(),
            "loss_pts": (l_pts / n_gt).detach(),
            "loss_topo": l_topo.detach(),
        }
