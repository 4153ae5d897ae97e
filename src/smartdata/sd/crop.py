"""An ego-frame SD crop: the OSM road polylines around one frame, with aligned attributes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .attributes import RoadAttributes


@dataclass(frozen=True)
class SDPolyline:
    way_id: int
    points_xy: np.ndarray  # [K, 2] float32, ego frame, metres, in travel direction for one-way roads
    attributes: RoadAttributes

    def to_json(self) -> dict:
        a = self.attributes
        return {
            "way_id": self.way_id,
            "points": np.round(self.points_xy.astype(np.float64), 3).tolist(),
            "highway": a.highway,
            "road_class": a.road_class,
            "lanes": a.lanes,
            "oneway": a.oneway,
        }


@dataclass(frozen=True)
class SDCrop:
    frame_id: str
    polylines: list[SDPolyline]

    def to_json(self) -> dict:
        return {"frame_id": self.frame_id, "polylines": [p.to_json() for p in self.polylines]}
