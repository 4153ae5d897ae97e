"""Training losses after matching: focal loss for lane scores, L1 for points, focal loss for topology.

L = w_cls · FL(logits, y) / N + w_pts · Σ_matched mean|P − G|₁ / N + w_topo · FL(T, A*) / max(1, #pairs)
where y marks matched queries, A*_{ik} = A[m(i), m(k)] for matched pairs (0 elsewhere), and N = max(1, #GT).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .matcher import hungarian_match


def sigmoid_focal(logits: torch.Tensor, targets: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    p = logits.sigmoid()
    ce = F.binary_cross_entropy_with_logits(logits, targets, reduction="none")
    p_t = p * targets + (1 - p) * (1 - targets)
    a_t = alpha * targets + (1 - alpha) * (1 - targets)
    return (a_t * (1 - p_t) ** gamma * ce).sum()


class SetCriterion(nn.Module):
    def __init__(self, w_cls: float, w_pts: float, w_topo: float) -> None:
        super().__init__()
        self.w_cls, self.w_pts, self.w_topo = w_cls, w_pts, w_topo

    def forward(self, outputs: dict, targets: list[dict]) -> dict:
        logits, points, topo = outputs["pred_logits"], outputs["pred_points"], outputs["pred_topology"]
        gts = [t["points"] for t in targets]
        matches = hungarian_match(logits, points, gts, self.w_cls, self.w_pts)
        n_gt = max(1, sum(len(g) for g in gts))
        cls_t = torch.zeros_like(logits)
        topo_t = torch.zeros_like(topo)
        l_pts = logits.new_zeros(())
        for b, (qi, gj) in enumerate(matches):
            if len(qi) == 0:
                continue
            cls_t[b, qi] = 1.0
            l_pts = l_pts + (points[b, qi] - gts[b][gj]).abs().mean(dim=(1, 2)).sum()
            adj = targets[b]["topology"].to(topo)
            topo_t[b][qi[:, None], qi[None, :]] = adj[gj[:, None], gj[None, :]]
        l_cls = sigmoid_focal(logits, cls_t) / n_gt
        l_topo = sigmoid_focal(topo, topo_t) / n_gt
        loss = self.w_cls * l_cls + self.w_pts * l_pts / n_gt + self.w_topo * l_topo
        return {"loss": loss, "loss_cls": l_cls.detach(), "loss_pts": (l_pts / n_gt).detach(), "loss_topo": l_topo.detach()}
