"""From a parsed mapping of frames (our JSON form, the OpenLane-V2 pickles) to ``LaneSet`` s.

Accepted shapes: ``{frame_key: {"lane_centerline": [{"id", "points", "confidence"?}], "topology_lclc": [[…]]}}``
(GT without confidences; optional per-frame ``"city"`` / ``"scenario_id"`` kept as meta), the official submission
``{"results": {(split, segment, timestamp): {"predictions": …}}}`` and ground-truth pickles keyed by the same tuples
(annotation dicts, or ``{"annotation": …}``). Tuple keys become ``"split/segment/timestamp"``.
"""

from __future__ import annotations

from ..errors import EvaluationInputError
from .frame_data import LaneSet

META_FIELDS = ("city", "scenario_id")


TOPOLOGY_MISSING = "topology_missing"  # meta flag: the frame had lanes but no topology_lclc


def frame_key(key: object) -> str:
    if isinstance(key, (tuple, list)):
        return "/".join(str(k) for k in key)
    return str(key)


def lane_sets_from_mapping(data: dict, is_gt: bool, source: str) -> dict[str, LaneSet]:
    """``source`` (a path, or a word such as "val") starts every error message."""
    if not isinstance(data, dict):
        raise EvaluationInputError(f"{source}: expected a mapping of frame keys to frames")
    if "results" in data and isinstance(data["results"], dict):
        data = data["results"]  # official submission
    out: dict[str, LaneSet] = {}
    for key, frame in data.items():
        k = frame_key(key)
        if isinstance(frame, dict) and "predictions" in frame:
            frame = frame["predictions"]
        if isinstance(frame, dict) and "annotation" in frame:
            frame = frame["annotation"]
        if not isinstance(frame, dict) or "lane_centerline" not in frame:
            raise EvaluationInputError(f"{source}: frame {k!r} has no 'lane_centerline' list")
        meta = {m: frame[m] for m in META_FIELDS if m in frame}
        if "topology_lclc" not in frame and len(frame["lane_centerline"]) > 1:
            meta[TOPOLOGY_MISSING] = True  # scored as "no links"; `smart eval` warns (or fails with --strict)
        try:
            out[k] = LaneSet.build(k, frame["lane_centerline"], frame.get("topology_lclc"), is_gt, meta)
        except EvaluationInputError as exc:
            raise EvaluationInputError(f"{source}: {exc}") from None
    return out
