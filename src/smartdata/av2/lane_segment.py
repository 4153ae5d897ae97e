"""One lane segment of an AV2 vector map, with its boundaries and its centerline."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.polyline import cumulative_length_m, interpolate_at_fractions, length_m

LANE_TYPES = ("VEHICLE", "BUS", "BIKE")


def points_from_json(items: list[dict]) -> np.ndarray:
    """``[{"x", "y", "z"}, …]`` → ``[N, 3]`` float64 (z = 0 when absent)."""
    return np.array([[p["x"], p["y"], p.get("z", 0.0)] for p in items], dtype=np.float64).reshape(-1, 3)


def midpoint_line(left: np.ndarray, right: np.ndarray, num_points: int | None = None) -> np.ndarray:
    """Centerline between two boundaries: both resampled evenly by arc length to the same count, averaged.

    With ``num_points`` unset, one vertex about every metre of the longer boundary (at least 10).
    """
    if num_points is None:
        num_points = max(10, int(np.ceil(max(length_m(left), length_m(right)))) + 1)
    fr = np.linspace(0.0, 1.0, num_points)
    return 0.5 * (interpolate_at_fractions(left, fr) + interpolate_at_fractions(right, fr))


@dataclass(frozen=True)
class LaneSegment:
    """A directed lane segment in the city frame (metres)."""

    id: int
    lane_type: str  # VEHICLE, BUS or BIKE
    is_intersection: bool
    left_boundary: np.ndarray  # [N, 3]
    right_boundary: np.ndarray  # [M, 3]
    left_mark_type: str
    right_mark_type: str
    successors: tuple[int, ...]
    predecessors: tuple[int, ...]
    left_neighbor_id: int | None
    right_neighbor_id: int | None
    centerline_given: np.ndarray | None = None  # [K, 3] from the file (forecasting maps; z there is 0)

    def __post_init__(self) -> None:
        for name in ("left_boundary", "right_boundary"):
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < 2:
                raise ValueError(f"lane segment {self.id}: {name} must be [N>=2, 3], got {arr.shape}")

    @classmethod
    def from_json(cls, d: dict) -> "LaneSegment":
        centerline = d.get("centerline")
        return cls(
            id=int(d["id"]),
            lane_type=str(d["lane_type"]),
            is_intersection=bool(d["is_intersection"]),
            left_boundary=points_from_json(d["left_lane_boundary"]),
            right_boundary=points_from_json(d["right_lane_boundary"]),
            left_mark_type=str(d.get("left_lane_mark_type", "UNKNOWN")),
            right_mark_type=str(d.get("right_lane_mark_type", "UNKNOWN")),
            successors=tuple(int(s) for s in d.get("successors") or ()),
            predecessors=tuple(int(s) for s in d.get("predecessors") or ()),
            left_neighbor_id=None if d.get("left_neighbor_id") is None else int(d["left_neighbor_id"]),
            right_neighbor_id=None if d.get("right_neighbor_id") is None else int(d["right_neighbor_id"]),
            centerline_given=None if not centerline else points_from_json(centerline),
        )

    def centerline(self) -> np.ndarray:
        """``[K, 3]`` centerline with z from the boundaries.

        Forecasting maps carry a centerline whose z is 0: its x/y are kept and z is taken from the
        boundary midline at the same arc-length fraction. Sensor-log maps have none: the boundary midline.
        """
        mid = midpoint_line(self.left_boundary, self.right_boundary)
        if self.centerline_given is None or len(self.centerline_given) < 2:
            return mid
        c = self.centerline_given.copy()
        cum = cumulative_length_m(c[:, :2])
        fr = cum / cum[-1] if cum[-1] > 0 else np.zeros(len(c))
        c[:, 2] = interpolate_at_fractions(mid, fr)[:, 2]
        return c
