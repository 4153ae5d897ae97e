"""The evaluator's data contract: one frame of ground truth or predictions, validated on construction.

Two ways in: ``LaneSet.from_arrays`` (arrays, e.g. model outputs or a ``.npz`` file: no per-point Python objects)
and ``LaneSet.build`` (the JSON-shaped lists of our JSON form and of the OpenLane-V2 pickles), which stacks the
lanes of a frame into one array whenever they all have the same number of points and then calls ``from_arrays``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import EvaluationInputError
from .json_arrays import square_matrix, stack_lanes


@dataclass(frozen=True)
class LaneSet:
    """Lanes of one frame. GT: ``confidence`` None, topology 0/1 (int8). Predictions: scores.

    ``points`` holds N lanes, each ``[n_i, 3]`` float32 (ego frame, metres): one ``[N, P, 3]`` array when every lane
    has P points (the usual case, and what ``from_arrays`` keeps), else a list of arrays.
    """

    frame_key: str
    points: np.ndarray | Sequence[np.ndarray]  # [N, P, 3], or N arrays [n_i, 3]
    topology_lclc: np.ndarray  # [N, N]: int8 (GT) or float (scores)
    confidence: np.ndarray | None = None  # [N] float64 (predictions only)
    meta: dict | None = None  # e.g. {"city": "ATX"} for --by city

    def __len__(self) -> int:
        return len(self.points)

    @classmethod
    def from_arrays(
        cls,
        frame_key: str,
        points: npt.ArrayLike | Sequence[npt.ArrayLike],
        topology: npt.ArrayLike | None = None,
        confidence: npt.ArrayLike | None = None,
        meta: dict | None = None,
    ) -> LaneSet:
        """A frame from arrays: ``points [N, P, 3]`` (metres; P ≥ 2 for GT, ≥ 1 for predictions) or a list of N
        ``[n_i, 3]`` arrays, ``topology [N, N]`` (0/1 for GT, scores for predictions; None: no edges) and
        ``confidence [N]`` (None for ground truth). Accepts NumPy arrays, anything ``np.asarray`` takes, and CPU
        tensors; copies only where a dtype changes."""
        is_gt = confidence is None
        what = "ground truth" if is_gt else "prediction"
        pts: np.ndarray | list[np.ndarray]
        if not isinstance(points, (list, tuple)):  # one array (or tensor) for the frame
            pts = np.asarray(points, dtype=np.float32)
            if pts.ndim != 3 and not (pts.ndim == 1 and len(pts) == 0):
                raise EvaluationInputError(f"frame {frame_key}: {what} points have shape {pts.shape}, need [N, P, 3]")
            if pts.ndim == 1:  # an empty frame
                pts = np.zeros((0, 11, 3), np.float32)
            _check_points(frame_key, what, pts, is_gt, first_lane=0)
        else:
            pts = [np.asarray(p, dtype=np.float32) for p in points]
            for i, p in enumerate(pts):
                _check_points(frame_key, what, p[None] if p.ndim == 2 else p, is_gt, first_lane=i)
        n = len(pts)
        conf = None
        if not is_gt:
            conf = np.asarray(confidence, dtype=np.float64).reshape(-1)
            if len(conf) != n:
                raise EvaluationInputError(f"frame {frame_key}: {len(conf)} confidences for {n} predicted lanes")
            if not np.all(np.isfinite(conf)):
                i = int(np.nonzero(~np.isfinite(conf))[0][0])
                raise EvaluationInputError(f"frame {frame_key}: prediction lane {i} has a NaN confidence")
        topo = _topology(frame_key, what, topology, n, is_gt)
        return cls(frame_key, pts, topo, conf, meta)

    @classmethod
    def build(
        cls, frame_key: str, lanes: list, topology: npt.ArrayLike | None, is_gt: bool, meta: dict | None = None
    ) -> LaneSet:
        """From JSON-shaped lanes: ``[{"points": [[x, y, z], …], "confidence": c}, …]`` (GT: no confidence; a lane
        may also be its bare point list; points may be arrays, as in the OpenLane-V2 pickles)."""
        what = "ground truth" if is_gt else "prediction"
        conf = None if is_gt else _confidences(frame_key, lanes)
        if isinstance(topology, list) and len(topology):  # JSON lists; if irregular, from_arrays names the shape
            matrix = square_matrix(topology, len(lanes))
            topology = topology if matrix is None else matrix
        raws = []
        for i, lane in enumerate(lanes):
            if isinstance(lane, dict) and "points" not in lane:
                raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} has no 'points'")
            raws.append(lane["points"] if isinstance(lane, dict) else lane)
        stacked = _stack(raws)
        if stacked is not None:  # the usual case: every lane has P points, one array for the frame
            return cls.from_arrays(frame_key, stacked, topology, conf, meta)
        pts = []
        for i, raw in enumerate(raws):  # ragged or malformed: lane by lane, so that the error names the lane
            try:
                p = np.asarray(raw, dtype=np.float32)
            except (TypeError, ValueError):
                raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} has non-numeric points") from None
            _check_points(frame_key, what, p[None] if p.ndim == 2 else p, is_gt, first_lane=i)
            pts.append(p)
        return cls.from_arrays(frame_key, pts, topology, conf, meta)


def _confidences(frame_key: str, lanes: list) -> np.ndarray:
    try:
        return np.fromiter((lane["confidence"] for lane in lanes), dtype=np.float64, count=len(lanes))
    except (TypeError, ValueError, KeyError, IndexError):
        pass  # lane by lane, so that the error names the lane
    for i, lane in enumerate(lanes):
        if not isinstance(lane, dict) or "confidence" not in lane:
            raise EvaluationInputError(f"frame {frame_key}: prediction lane {i} has no 'confidence'")
        try:
            float(lane["confidence"])
        except (TypeError, ValueError):
            raise EvaluationInputError(f"frame {frame_key}: prediction lane {i} has a non-numeric confidence") from None
    return np.array([float(lane["confidence"]) for lane in lanes], dtype=np.float64)


def _stack(raws: list) -> np.ndarray | None:
    """``[N, P, 3]`` float32 when every lane is ``[P, 3]`` numbers (lists, or arrays as in the pickles), else None."""
    if not raws:
        return np.zeros((0, 11, 3), np.float32)
    if isinstance(raws[0], (list, tuple)):
        return stack_lanes(raws)
    try:
        stacked = np.asarray(raws, dtype=np.float32)
    except (TypeError, ValueError):
        return None
    return stacked if stacked.ndim == 3 and stacked.shape[2] == 3 else None


def _check_points(frame_key: str, what: str, pts: np.ndarray, is_gt: bool, first_lane: int) -> None:
    """``pts [K, n, 3]``: K lanes of one shape, numbered from ``first_lane`` in messages."""
    if pts.ndim != 3 or pts.shape[2] != 3 or pts.shape[1] < (2 if is_gt else 1):
        need = "[n>=2, 3]" if is_gt else "[k>=1, 3]"
        shape = pts.shape[1:] if pts.ndim == 3 else pts.shape
        raise EvaluationInputError(
            f"frame {frame_key}: {what} lane {first_lane} points have shape {shape}, need {need}"
        )
    finite = np.isfinite(pts).all(axis=(1, 2))
    if not finite.all():
        i = first_lane + int(np.nonzero(~finite)[0][0])
        raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} has NaN or infinite points")


def _topology(frame_key: str, what: str, topology: Any, n: int, is_gt: bool) -> np.ndarray:  # array-like or None
    if n == 0:
        topo = np.zeros((0, 0))
    elif topology is None or len(topology) == 0:
        topo = np.zeros((n, n))
    else:
        try:
            topo = np.asarray(topology, dtype=np.float64) if isinstance(topology, list) else np.asarray(topology)
        except (TypeError, ValueError):
            raise EvaluationInputError(
                f"frame {frame_key}: {what} topology_lclc is not a ({n}, {n}) matrix of numbers (ragged rows or "
                "non-numeric values)"
            ) from None
    if topo.shape != (n, n):
        raise EvaluationInputError(
            f"frame {frame_key}: {what} topology_lclc has shape {topo.shape}, need ({n}, {n}) for {n} lanes"
        )
    if is_gt:
        if not np.all((topo == 0) | (topo == 1)):
            raise EvaluationInputError(f"frame {frame_key}: ground-truth topology_lclc must be 0/1")
        return topo.astype(np.int8)
    if topo.dtype.kind != "f":
        topo = topo.astype(np.float64)
    if not np.all(np.isfinite(topo)):
        raise EvaluationInputError(f"frame {frame_key}: prediction topology_lclc has NaN or infinite scores")
    return topo
