"""Reading ground truth and predictions for the evaluator.

Accepted forms:
* our JSON: ``{frame_key: {"lane_centerline": [{"id", "points", "confidence"?}], "topology_lclc": [[…]]}}``
  (GT without confidences; optional per-frame ``"city"`` used by ``--by city``);
* the official OpenLane-V2 submission pickle (``{"results": {(split, segment, timestamp): {"predictions": …}}}``)
  and OpenLane-V2 ground-truth pickles keyed by the same tuples (annotation dicts, or ``{"annotation": …}``);
* a dataset folder of our Parquet shards (ground truth from ``lane_points`` / ``lane_succ``).
Tuple keys become ``"split/segment/timestamp"``.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

from ..errors import EvaluationInputError
from .frame_data import LaneSet


def frame_key(key) -> str:
    if isinstance(key, (tuple, list)):
        return "/".join(str(k) for k in key)
    return str(key)


def lane_sets_from_mapping(data: dict, is_gt: bool, source: str) -> dict[str, LaneSet]:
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
        meta = {m: frame[m] for m in ("city", "scenario_id") if m in frame}
        try:
            out[k] = LaneSet.build(k, frame["lane_centerline"], frame.get("topology_lclc"), is_gt, meta)
        except EvaluationInputError as exc:
            raise EvaluationInputError(f"{source}: {exc}") from None
    return out


def load_lane_sets(path: str | Path, is_gt: bool, split: str | None = None, splits_file: str | None = None) -> dict[str, LaneSet]:
    p = Path(path)
    if p.is_dir():
        from .shard_gt import gt_from_dataset

        return gt_from_dataset(p, split=split, splits_file=splits_file)
    if not p.is_file():
        raise EvaluationInputError(f"{p}: file not found")
    try:
        if p.suffix in (".pkl", ".pickle"):
            with p.open("rb") as fh:
                data = pickle.load(fh)
        else:
            data = json.loads(p.read_text())
    except (OSError, ValueError, pickle.UnpicklingError, EOFError) as exc:
        raise EvaluationInputError(f"{p}: cannot read ({type(exc).__name__}: {exc})") from None
    return lane_sets_from_mapping(data, is_gt, str(p))
