"""The evaluator's data contract: one frame of ground truth or predictions, validated on construction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EvaluationInputError


@dataclass(frozen=True)
class LaneSet:
    """Lanes of one frame. GT: ``confidence`` None, topology 0/1 (int8). Predictions: scores."""

    frame_key: str
    points: list[np.ndarray]  # each [n_i, 3] float32, ego frame, metres
    topology_lclc: np.ndarray  # [N, N]: int8 (GT) or float (scores)
    confidence: np.ndarray | None = None  # [N] float64 (predictions only)
    meta: dict | None = None  # e.g. {"city": "ATX"} for --by city

    def __len__(self) -> int:
        return len(self.points)

    @classmethod
    def build(cls, frame_key: str, lanes: list, topology, is_gt: bool, meta: dict | None = None) -> "LaneSet":
        what = "ground truth" if is_gt else "prediction"
        pts: list[np.ndarray] = []
        conf: list[float] = []
        for i, lane in enumerate(lanes):
            raw = lane["points"] if isinstance(lane, dict) else lane
            try:
                p = np.asarray(raw, dtype=np.float32)
            except (TypeError, ValueError):
                raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} has non-numeric points") from None
            if p.ndim != 2 or p.shape[1] != 3 or len(p) < (2 if is_gt else 1):
                need = "[n>=2, 3]" if is_gt else "[k>=1, 3]"
                raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} points have shape {p.shape}, need {need}")
            if not np.all(np.isfinite(p)):
                raise EvaluationInputError(f"frame {frame_key}: {what} lane {i} has NaN or infinite points")
            pts.append(p)
            if not is_gt:
                if not isinstance(lane, dict) or "confidence" not in lane:
                    raise EvaluationInputError(f"frame {frame_key}: prediction lane {i} has no 'confidence'")
                c = float(lane["confidence"])
                if not np.isfinite(c):
                    raise EvaluationInputError(f"frame {frame_key}: prediction lane {i} has a NaN confidence")
                conf.append(c)
        n = len(pts)
        topo = np.asarray(topology if topology is not None and len(topology) else np.zeros((n, n)))
        if n == 0:
            topo = np.zeros((0, 0))
        if topo.shape != (n, n):
            raise EvaluationInputError(
                f"frame {frame_key}: {what} topology_lclc has shape {topo.shape}, need ({n}, {n}) for {n} lanes"
            )
        if is_gt:
            if not np.all(np.isin(topo, (0, 1))):
                raise EvaluationInputError(f"frame {frame_key}: ground-truth topology_lclc must be 0/1")
            topo = topo.astype(np.int8)
        else:
            topo = topo.astype(np.float64) if topo.dtype.kind != "f" else topo
            if not np.all(np.isfinite(topo)):
                raise EvaluationInputError(f"frame {frame_key}: prediction topology_lclc has NaN or infinite scores")
        return cls(frame_key, pts, topo, None if is_gt else np.asarray(conf, dtype=np.float64), meta)
