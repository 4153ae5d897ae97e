"""From model outputs to the evaluator's JSON form: scores σ(logit), metric points, topology σ(logit − logit(t)).

The topology decision threshold t (default 0.5) is mapped to 0.5, the cut the OpenLane-V2 TOP_ll metric
applies; a run's calibrated t lives in ``<run>/topology_calibration.json`` (see ``topology_calibration``).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ..point_norm import denormalise_points


@torch.no_grad()
def prediction_arrays(outputs: dict, topology_threshold: float = 0.5):
    """(scores [B, Q], points [B, Q, P, 3] metres, topology [B, Q, Q]) on the CPU: σ(logit), denormalised points,
    σ(topology logit − logit(t)) so that the decision threshold t reads 0.5."""
    if not 0.0 < topology_threshold < 1.0:
        raise ValueError(f"topology_threshold must lie in (0, 1), got {topology_threshold}")
    scores = outputs["pred_logits"].sigmoid().cpu()
    pts = denormalise_points(outputs["pred_points"]).cpu()
    shift = math.log(topology_threshold / (1.0 - topology_threshold))
    topo = (outputs["pred_topology"].float() - shift).sigmoid().cpu()
    return scores, pts, topo


@torch.no_grad()
def to_predictions(
    outputs: dict,
    frame_ids: list[str],
    max_lanes: int | None = None,
    min_score: float = 0.0,
    topology_threshold: float = 0.5,
) -> dict:
    scores, pts, topo = prediction_arrays(outputs, topology_threshold)
    out = {}
    for b, fid in enumerate(frame_ids):
        order = torch.argsort(scores[b], descending=True)
        order = order[scores[b][order] >= min_score][:max_lanes]
        idx = order.numpy()
        out[fid] = {
            "lane_centerline": [
                {
                    "id": int(k),
                    "points": np.round(pts[b, i].numpy().astype(np.float64), 3).tolist(),
                    "confidence": float(scores[b, i]),
                }
                for k, i in enumerate(idx)
            ],
            "topology_lclc": np.round(topo[b][np.ix_(idx, idx)].numpy().astype(np.float64), 4).tolist(),
        }
    return out
