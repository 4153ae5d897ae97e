"""Writing lane sets (predictions, or ground truth) in the forms ``smart eval`` reads, chosen by the suffix.

| suffix | form | memory while writing |
| --- | --- | --- |
| ``.json`` | our JSON form (``smartdata.json_map_writer``: the bytes of ``json.dumps(m, indent=1)``) | one frame |
| ``.npz`` | the compact binary form (``lanes_npz``): 10× faster to read, ≈ 4× smaller | one frame |
| ``.pkl`` / ``.pickle`` | the official OpenLane-V2 submission (keys split on "/" into tuples) | whole file |

A frame is a ``LaneSet`` or the JSON-shaped dict that ``model.postprocess`` returns (validated on the way in, so
that a file that was written can be read). Stream with ``LaneSetWriter``; ``write_predictions`` writes a mapping.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from smartdata.atomic import CloseOrAbort

from ..errors import EvaluationInputError
from .frame_data import LaneSet
from .mapping import META_FIELDS

FORMATS = {".json": "json", ".npz": "npz", ".pkl": "pkl", ".pickle": "pkl"}


def format_of(path: str | Path) -> str:
    suffix = Path(path).suffix
    if suffix not in FORMATS:
        raise EvaluationInputError(f"{path}: unknown lane-set format {suffix!r}; name the file .json, .npz or .pkl")
    return FORMATS[suffix]


class LaneSetWriter(CloseOrAbort):
    """``with LaneSetWriter(path) as w: w.write(frame_key, frame)``; an exception leaves no file behind."""

    def __init__(self, path: str | Path, is_gt: bool = False, fmt: str | None = None) -> None:
        self.path, self.is_gt = Path(path), is_gt
        self.fmt = fmt or format_of(path)
        if self.fmt == "json":
            from smartdata.json_map_writer import JsonMapWriter

            self._json = JsonMapWriter(self.path)
        elif self.fmt == "npz":
            from .lanes_npz import NpzLaneWriter

            self._npz = NpzLaneWriter(self.path, is_gt)
        elif self.fmt == "pkl":
            self._results: dict = {}
        else:
            raise EvaluationInputError(f"unknown lane-set format {self.fmt!r}: use json, npz or pkl")
        self.count = 0

    def write(self, frame_key: str, frame: LaneSet | dict) -> None:
        lanes = frame if isinstance(frame, LaneSet) else _lane_set(frame_key, frame, self.is_gt)
        if self.fmt == "json":
            self._json.write(frame_key, frame if isinstance(frame, dict) else _json_frame(lanes))
        elif self.fmt == "npz":
            self._npz.write(frame_key, lanes)
        else:
            self._results[tuple(frame_key.split("/"))] = _submission_frame(lanes)
        self.count += 1

    def close(self) -> None:
        if self.fmt == "json":
            self._json.close()
        elif self.fmt == "npz":
            self._npz.close()
        else:
            from smartdata.atomic import atomic_write_bytes

            body = {"method": "smart", "results": self._results} if not self.is_gt else self._results
            atomic_write_bytes(self.path, pickle.dumps(body, protocol=pickle.HIGHEST_PROTOCOL))

    def abort(self) -> None:
        if self.fmt == "json":
            self._json.abort()
        elif self.fmt == "npz":
            self._npz.abort()


def write_predictions(path: str | Path, preds: Mapping[str, LaneSet | dict], fmt: str | None = None) -> int:
    """Write ``{frame_key: frame}`` predictions to ``path`` (format from the suffix unless ``fmt``) → frames written."""
    with LaneSetWriter(path, is_gt=False, fmt=fmt) as writer:
        for key, frame in preds.items():
            writer.write(key, frame)
    return writer.count


def write_ground_truth(path: str | Path, gt: Mapping[str, LaneSet | dict], fmt: str | None = None) -> int:
    with LaneSetWriter(path, is_gt=True, fmt=fmt) as writer:
        for key, frame in gt.items():
            writer.write(key, frame)
    return writer.count


def _lane_set(frame_key: str, frame: dict, is_gt: bool) -> LaneSet:
    if not isinstance(frame, dict) or "lane_centerline" not in frame:
        raise EvaluationInputError(f"frame {frame_key!r} has no 'lane_centerline' list")
    meta = {m: frame[m] for m in META_FIELDS if m in frame}
    return LaneSet.build(frame_key, frame["lane_centerline"], frame.get("topology_lclc"), is_gt, meta)


def _json_frame(lanes: LaneSet) -> dict:
    out = dict(lanes.meta or {})
    out["lane_centerline"] = [
        {"id": i, "points": np.asarray(p, dtype=np.float64).tolist()}
        | ({} if lanes.confidence is None else {"confidence": float(lanes.confidence[i])})
        for i, p in enumerate(lanes.points)
    ]
    out["topology_lclc"] = lanes.topology_lclc.tolist()
    return out


def _submission_frame(lanes: LaneSet) -> dict:
    """A frame of the official submission (float32 arrays, no traffic elements); GT: an annotation (int8 topology)."""
    n = len(lanes)
    centerlines = [
        {"id": i, "points": np.asarray(p, dtype=np.float32), "confidence": float(lanes.confidence[i])}
        if lanes.confidence is not None
        else {"id": i, "points": np.asarray(p, dtype=np.float32)}
        for i, p in enumerate(lanes.points)
    ]
    topology = lanes.topology_lclc.astype(np.int8 if lanes.confidence is None else np.float32)
    frame = {
        "lane_centerline": centerlines,
        "topology_lclc": topology,
        "traffic_element": [],
        "topology_lcte": np.zeros((n, 0), dtype=np.float32),
    }
    return dict(frame, **(lanes.meta or {})) if lanes.confidence is None else {"predictions": frame}
