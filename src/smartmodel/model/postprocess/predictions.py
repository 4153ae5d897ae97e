"""From model outputs to the evaluator's JSON form: scores σ(logit), metric points, topology σ(logit − logit(t)),
and, with ``connectors`` settings, junction connectors appended per frame (``junction_connectors``); with
``border_snap_m`` > 0, lane ends that stop that close to the crop's border are carried onto it (``border_snap``).

The topology decision threshold t (default 0.5) is mapped to 0.5, the cut the OpenLane-V2 TOP_ll metric
applies; a run's calibrated t lives in ``<run>/topology_calibration.json`` (see ``topology_calibration``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import torch

from ...data.point_norm import denormalise_points
from .border_snap import snap_ends_to_border
from .junction_connectors import ConnectorSettings, complete_junctions


@torch.no_grad()
def prediction_arrays(
    outputs: dict, topology_threshold: float = 0.5
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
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
    connectors: ConnectorSettings | None = None,
    border_snap_m: float = 0.0,
) -> dict:
    out = {}
    arrays = frame_arrays(outputs, topology_threshold, connectors, border_snap_m)
    for fid, (points, score, topology) in zip(frame_ids, arrays):
        keep = np.nonzero(score >= min_score)[0][:max_lanes]  # frame_arrays sorts by score
        out[fid] = prediction_frame(points, score, topology, keep)
    return out


def prediction_frame(points: np.ndarray, scores: np.ndarray, topology: np.ndarray, keep: np.ndarray) -> dict:
    """One frame in the evaluator's JSON form: the lanes ``keep`` (in that order), points to 1 mm, links to 1e-4."""
    return {
        "lane_centerline": [
            {"id": int(k), "points": np.round(points[i].astype(np.float64), 3).tolist(), "confidence": float(scores[i])}
            for k, i in enumerate(keep)
        ],
        "topology_lclc": np.round(topology[np.ix_(keep, keep)].astype(np.float64), 4).tolist(),
    }


def frame_arrays(
    outputs: dict,
    topology_threshold: float = 0.5,
    connectors: ConnectorSettings | None = None,
    border_snap_m: float = 0.0,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per frame ``(points [N, P, 3] float32 metres, scores [N], topology [N, N])`` as NumPy, lanes by descending
    score; with ``connectors``, junction connectors are added (``complete_junctions``) before the sort, then with
    ``border_snap_m`` > 0 every lane's ends within that reach of the border are moved onto it."""
    scores, pts, topo = prediction_arrays(outputs, topology_threshold)
    for b in range(scores.shape[0]):
        p, s, t = pts[b].numpy(), scores[b].numpy(), topo[b].numpy()
        if connectors is not None:
            p, s, t = complete_junctions(p, s, t, connectors)
        if border_snap_m > 0:
            p = snap_ends_to_border(p, border_snap_m)
        order = np.argsort(-s, kind="stable")
        yield p[order], s[order], t[np.ix_(order, order)]
