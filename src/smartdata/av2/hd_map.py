"""An AV2 vector map (``log_map_archive_*.json``): lane segments, drivable areas, pedestrian crossings.

Real maps have incomplete ``predecessors`` lists and successors that point outside the file: on load,
dangling ids are dropped and both lists are rebuilt from the union of the links stated either way.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import InputFileError
from ..storage.location import as_location
from ..storage.object_path import ObjectPath
from .lane_segment import LaneSegment, points_from_json

_CITY_IN_NAME = re.compile(r"____([A-Z]{3})_city_")


@dataclass(frozen=True)
class DrivableArea:
    id: int
    boundary: np.ndarray  # [N, 3] city frame


@dataclass(frozen=True)
class PedestrianCrossing:
    id: int
    edge1: np.ndarray  # [2, 3]
    edge2: np.ndarray  # [2, 3]

    def polygon(self) -> np.ndarray:
        """The crossing as a closed quadrilateral ``[4, 3]``: edge1 forward, edge2 back."""
        return np.concatenate([self.edge1, self.edge2[::-1]])


@dataclass(frozen=True)
class LinkRepairs:
    """What loading changed in the map's topology (reported, never silent)."""

    dangling_successors: int = 0
    dangling_predecessors: int = 0
    predecessors_added: int = 0
    successors_added: int = 0


@dataclass(frozen=True)
class HDMap:
    path: str
    lane_segments: dict[int, LaneSegment]
    drivable_areas: dict[int, DrivableArea]
    pedestrian_crossings: dict[int, PedestrianCrossing]
    city_code_in_name: str | None = None  # sensor-log maps name their city: ``____PIT_city_57819``
    repairs: LinkRepairs = field(default_factory=LinkRepairs)

    @classmethod
    def from_json_file(cls, path: str | Path | ObjectPath) -> "HDMap":
        path = as_location(path)
        if not path.is_file():
            raise InputFileError(path, "map file not found")
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputFileError(path, f"malformed map JSON ({exc})") from None
        try:
            return cls.from_dict(data, str(path))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputFileError(path, f"not an AV2 map: {type(exc).__name__} {exc}") from None

    @classmethod
    def from_dict(cls, data: dict, path: str = "<memory>") -> "HDMap":
        if not isinstance(data, dict) or "lane_segments" not in data:
            raise ValueError("no 'lane_segments' key")
        lanes = {int(k): LaneSegment.from_json(v) for k, v in data["lane_segments"].items()}
        areas = {
            int(k): DrivableArea(int(v["id"]), points_from_json(v["area_boundary"]))
            for k, v in (data.get("drivable_areas") or {}).items()
        }
        crossings = {
            int(k): PedestrianCrossing(int(v["id"]), points_from_json(v["edge1"]), points_from_json(v["edge2"]))
            for k, v in (data.get("pedestrian_crossings") or {}).items()
        }
        lanes, repairs = _repair_links(lanes)
        m = _CITY_IN_NAME.search(Path(path).name)
        return cls(path, lanes, areas, crossings, m.group(1) if m else None, repairs)

    def bounds_city_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) over every boundary vertex."""
        pts = self._boundary_vertices
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())

    @cached_property
    def _boundary_vertices(self) -> np.ndarray:
        return np.concatenate(
            [ls.left_boundary for ls in self.lane_segments.values()]
            + [ls.right_boundary for ls in self.lane_segments.values()]
        )

    def ground_height_m(self, x_m: float, y_m: float, k: int = 8) -> float:
        """Median z of the ``k`` lane-boundary vertices nearest to (x, y): the road height there."""
        pts = self._boundary_vertices
        d = np.hypot(pts[:, 0] - x_m, pts[:, 1] - y_m)
        idx = np.argsort(d)[:k]
        return float(np.median(pts[idx, 2]))


def _repair_links(lanes: dict[int, LaneSegment]) -> tuple[dict[int, LaneSegment], LinkRepairs]:
    edges: set[tuple[int, int]] = set()
    dangling_s = dangling_p = 0
    for ls in lanes.values():
        for s in ls.successors:
            if s in lanes:
                edges.add((ls.id, s))
            else:
                dangling_s += 1
        for p in ls.predecessors:
            if p in lanes:
                edges.add((p, ls.id))
            else:
                dangling_p += 1
    succ: dict[int, list[int]] = {k: [] for k in lanes}
    pred: dict[int, list[int]] = {k: [] for k in lanes}
    for a, b in sorted(edges):
        succ[a].append(b)
        pred[b].append(a)
    added_p = sum(len(set(pred[k]) - set(ls.predecessors)) for k, ls in lanes.items())
    added_s = sum(len(set(succ[k]) - set(ls.successors)) for k, ls in lanes.items())
    repaired = {k: replace(ls, successors=tuple(succ[k]), predecessors=tuple(pred[k])) for k, ls in lanes.items()}
    return repaired, LinkRepairs(dangling_s, dangling_p, added_p, added_s)
