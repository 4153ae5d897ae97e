"""The OpenLane-V2 evaluation of lane centerlines: DET_l, TOP_ll and (with traffic-element scores) OLS.

Evaluates exactly the GT frames; every GT frame needs a prediction entry; prediction frames not in the
GT are ignored (and counted). Per threshold τ ∈ {1, 2, 3} m the same greedy matches feed DET_l and
TOP_ll. OLS = ¼ · [DET_l + DET_t + √TOP_ll + √TOP_lt], reported only when DET_t and TOP_lt are supplied
(this project does not detect traffic elements).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import EvaluationInputError
from .det import average_precision, mean_float32
from .distance import relaxed_distances
from .frame_data import LaneSet
from .matching import match_thresholds
from .top import vertex_aps_of_frames

THRESHOLDS_M = (1.0, 2.0, 3.0)


@dataclass
class EvaluationResult:
    DET_l: float
    TOP_ll: float
    DET_l_per_threshold: dict[str, float]
    TOP_ll_per_threshold: dict[str, float]
    matches: dict[str, list[list[int | None]]]  # per threshold, per frame (GT order), per prediction
    tp_per_threshold: dict[str, int]
    n_frames: int
    n_gt: int
    n_pred: int
    ignored_pred_frames: int = 0
    OLS: float | None = None
    by_group: dict[str, "EvaluationResult"] = field(default_factory=dict)

    def to_json(self, with_matches: bool = False) -> dict:
        d = {
            "DET_l": self.DET_l,
            "TOP_ll": self.TOP_ll,
            "DET_l_per_threshold": self.DET_l_per_threshold,
            "TOP_ll_per_threshold": self.TOP_ll_per_threshold,
            "tp_per_threshold": self.tp_per_threshold,
            "n_frames": self.n_frames,
            "n_gt": self.n_gt,
            "n_pred": self.n_pred,
            "ignored_pred_frames": self.ignored_pred_frames,
        }
        if self.OLS is not None:
            d["OLS"] = self.OLS
        if with_matches:
            d["matches"] = self.matches
        if self.by_group:
            d["by"] = {k: v.to_json() for k, v in self.by_group.items()}
        return d


def ols(det_l: float, top_ll: float, det_t: float, top_lt: float) -> float:
    return 0.25 * (det_l + det_t + math.sqrt(max(top_ll, 0.0)) + math.sqrt(max(top_lt, 0.0)))


def evaluate(
    gt: dict[str, LaneSet],
    pred: dict[str, LaneSet],
    thresholds_m: tuple[float, ...] = THRESHOLDS_M,
    det_t: float | None = None,
    top_lt: float | None = None,
    by: str | None = None,
) -> EvaluationResult:
    missing = [k for k in gt if k not in pred]
    if missing:
        raise EvaluationInputError(
            f"{len(missing)} ground-truth frame(s) have no prediction entry, e.g. {missing[0]!r}: "
            "predict every GT frame (an empty lane list is fine) or evaluate on a matching split"
        )
    keys = list(gt)
    pairs = [(gt[k], pred[k]) for k in keys]
    result = _evaluate_pairs(pairs, thresholds_m)
    result.ignored_pred_frames = sum(1 for k in pred if k not in gt)
    if (det_t is None) != (top_lt is None):
        raise EvaluationInputError("OLS needs both DET_t and TOP_lt (or neither)")
    if det_t is not None and top_lt is not None:  # both or neither (checked above)
        result.OLS = ols(result.DET_l, result.TOP_ll, det_t, top_lt)
    if by:
        groups: dict[str, list[int]] = {}
        for i, k in enumerate(keys):
            value = (gt[k].meta or {}).get(by)
            if value is None:
                raise EvaluationInputError(f"frame {k!r} has no {by!r} field to group by")
            groups.setdefault(str(value), []).append(i)
        for g, idx in sorted(groups.items()):
            result.by_group[g] = _evaluate_pairs([pairs[i] for i in idx], thresholds_m)
    return result


def _matched_pred_of_gt(n_gt: int, matched: np.ndarray) -> np.ndarray:
    """Inverse of the matching: for each GT lane, the index of its prediction or −1."""
    out = np.full(n_gt, -1, dtype=np.int64)
    hit = np.nonzero(matched >= 0)[0]
    out[matched[hit]] = hit
    return out


def _scores(pred: LaneSet) -> np.ndarray:
    """The confidences ``[N]`` of a prediction frame (an empty frame may have none)."""
    if pred.confidence is not None:
        return pred.confidence
    if len(pred):
        raise EvaluationInputError(f"frame {pred.frame_key!r}: predicted lanes without confidences (ground truth?)")
    return np.zeros(0)


def _evaluate_pairs(pairs: list[tuple[LaneSet, LaneSet]], thresholds_m: tuple[float, ...]) -> EvaluationResult:
    dists = relaxed_distances(pairs, max_threshold_m=max(thresholds_m))
    n_gt = sum(len(g) for g, _ in pairs)
    n_pred = sum(len(p) for _, p in pairs)
    scores = [_scores(p) for _, p in pairs]
    confidence = np.concatenate(scores) if n_pred else np.zeros(0)
    # per frame, per threshold: the matched GT index of every prediction (−1: none)
    frame_matches = [match_thresholds(d, s, thresholds_m) for d, s in zip(dists, scores)]
    with_gt = [f for f, (g, _) in enumerate(pairs) if len(g)]  # frames without GT lanes have no vertices
    vertex_aps = vertex_aps_of_frames(
        [
            (
                pairs[f][0].topology_lclc,
                pairs[f][1].topology_lclc,
                [_matched_pred_of_gt(len(pairs[f][0]), m) for m in frame_matches[f]],
            )
            for f in with_gt
        ]
    )
    det: dict[str, float] = {}
    top: dict[str, float] = {}
    matches: dict[str, list] = {}
    tps: dict[str, int] = {}
    all_vertex_aps: list[np.ndarray] = []
    aps = []
    for t, tau in enumerate(thresholds_m):
        key = str(float(tau))
        per_frame = [ms[t] for ms in frame_matches]
        is_tp = np.concatenate(per_frame) >= 0 if n_pred else np.zeros(0, dtype=bool)
        ap = average_precision(confidence, is_tp, n_gt)
        aps.append(ap)
        det[key] = float(ap)
        tps[key] = int(is_tp.sum())
        matches[key] = [[None if x < 0 else x for x in m.tolist()] for m in per_frame]
        vertex = [v[t] for v in vertex_aps]
        v = np.concatenate(vertex) if vertex else np.zeros(0)
        all_vertex_aps.append(v)
        top[key] = float(v.mean()) if len(v) else 0.0
    pooled = np.concatenate(all_vertex_aps)
    return EvaluationResult(
        DET_l=float(mean_float32(aps)),
        TOP_ll=float(pooled.mean()) if len(pooled) else 0.0,
        DET_l_per_threshold=det,
        TOP_ll_per_threshold=top,
        matches=matches,
        tp_per_threshold=tps,
        n_frames=len(pairs),
        n_gt=n_gt,
        n_pred=n_pred,
    )
