"""Lane scores checked against the dense fields, a prediction-time step (``[model] field_rescore``, or
``smart predict --field-rescore W``).

DET_l is an AP ranked by confidence, so a lane's score must say how close it lies to a real lane. The decoder's
score head learns that slowly (one quality-focal term on 100 queries), while the dense heads (``dense_heads``) are
supervised on every cell from the first step. This step asks the fields how far each predicted lane lies from a
centreline and how well it runs with the traffic:

    h_k    = σ·√(−2 ln heat(p_k)), the distance the heat implies (``field_sampling``), capped at 5 m
    d̂_k   = ‖offset(p_k)‖ (finer than a cell) where h_k ≤ b / 2, well inside the band b where the offset is
            supervised, else h_k                                                                   [metres]
    q_dist = exp(−max_k d̂_k / 2 m)                      (the quality the score head is trained to, ``criterion``)
    q_dir  = clamp(mean_k cos(tangent_k, direction(p_k)), 0, 1)   (a lane traced backwards matches nothing)
    score  = σ(logit)^(1−W) · (q_dist · q_dir)^W

with the fields sampled bilinearly at the lane's points p_k (ego metres → grid, ``dense_targets`` convention: row 0
at the front, column 0 on the left). W = 0 leaves the scores as they are. Needs ``dense_aux`` (the fields exist).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

from ..dense_targets import DenseTargetConfig
from ..point_norm import denormalise_points
from .field_sampling import sample_fields

QUALITY_SCALE_M = 2.0  # as ``criterion.match_quality``
EPS = 1e-6


def field_quality(
    points01: torch.Tensor,
    dense: dict,
    targets: DenseTargetConfig = DenseTargetConfig(),
    region: EgoRegion = DEFAULT_REGION,
) -> torch.Tensor:
    """``points01`` [B, Q, P, 3] normalised lanes, ``dense`` the heads' raw outputs → [B, Q] quality in [0, 1]."""
    pts = denormalise_points(points01[..., :2].float())  # [B, Q, P, 2] metres
    f = sample_fields(pts, dense, targets, region)
    offset_m = f["offset"].norm(dim=-1)
    dist_m = torch.where(f["heat_m"] <= targets.band_m / 2, offset_m.clamp(max=targets.band_m), f["heat_m"])
    q_dist = torch.exp(-dist_m.amax(dim=-1) / QUALITY_SCALE_M)
    tangent = pts[:, :, 1:] - pts[:, :, :-1]  # [B, Q, P − 1, 2]
    tangent = F.normalize(torch.cat([tangent, tangent[:, :, -1:]], dim=2), dim=-1)
    q_dir = (tangent * f["direction"]).sum(dim=-1).mean(dim=-1).clamp(0.0, 1.0)
    return q_dist * q_dir


def rescored_logits(logits: torch.Tensor, quality: torch.Tensor, weight: float) -> torch.Tensor:
    """σ(logit)^(1−W) · quality^W, back in logit space (so every later step reads scores as before)."""
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"field_rescore weight must lie in [0, 1], got {weight}")
    log_score = (1.0 - weight) * F.logsigmoid(logits.float()) + weight * torch.log(quality.clamp(min=EPS))
    score = log_score.exp().clamp(EPS, 1.0 - EPS)
    return torch.log(score) - torch.log1p(-score)
