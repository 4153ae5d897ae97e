"""Hungarian matching of predictions to ground-truth lanes (per sample), as in DETR.

Cost of assigning query i to GT lane j:  C_ij = w_cls · c_focal(p_i) + w_pts · mean |P_i − G_j|₁
with p_i = σ(logit_i), c_focal(p) = α(1 − p)^γ(−log p) − (1 − α) p^γ (−log(1 − p)) (α = 0.25, γ = 2),
points normalised to [0, 1]. Solved exactly with ``scipy.optimize.linear_sum_assignment``; the result
is invariant to the order of the GT lanes (up to exact cost ties).
"""

from __future__ import annotations

import torch
from scipy.optimize import linear_sum_assignment


@torch.no_grad()
def hungarian_match(
    logits: torch.Tensor, points: torch.Tensor, gt_points: list[torch.Tensor], w_cls: float, w_pts: float
) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """``logits [B, Q]``, ``points [B, Q, P, 3]``, ``gt_points[b] [G_b, P, 3]`` → per sample (query idx, gt idx)."""
    out = []
    prob = logits.sigmoid()
    alpha, gamma = 0.25, 2.0
    cost_cls = alpha * (1 - prob) ** gamma * (-(prob + 1e-8).log()) - (1 - alpha) * prob**gamma * (
        -(1 - prob + 1e-8).log()
    )
    for b, g in enumerate(gt_points):
        if len(g) == 0:
            empty = torch.zeros(0, dtype=torch.long)
            out.append((empty, empty))
            continue
        c_pts = torch.cdist(points[b].flatten(1), g.flatten(1), p=1) / g[0].numel()  # [Q, G]
        cost = w_cls * cost_cls[b][:, None] + w_pts * c_pts
        qi, gj = linear_sum_assignment(cost.cpu().numpy())
        out.append((torch.as_tensor(qi, dtype=torch.long), torch.as_tensor(gj, dtype=torch.long)))
    return out
