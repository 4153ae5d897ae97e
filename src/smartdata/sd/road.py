"""The road record every SD source yields: an OSM way id, its polyline in WGS84 and its tags."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RoadRecord:
    way_id: int
    lonlat_deg: np.ndarray  # [N, 2] (lon, lat), N >= 2, in OSM node order
    tags: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.lonlat_deg.ndim != 2 or self.lonlat_deg.shape[1] != 2 or len(self.lonlat_deg) < 2:
            raise ValueError(f"way {self.way_id}: polyline must be [N>=2, 2], got {self.lonlat_deg.shape}")


@dataclass(frozen=True)
class SkippedWay:
    """A way a source could not turn into a record, with the reason (reported, never silent)."""

    way_id: int
    reason: str


@dataclass
class RoadSet:
    """What a source read: records, skipped ways, and where it came from."""

    records: list[RoadRecord]
    skipped: list[SkippedWay]
    source: str
    bounds_lonlat: tuple[float, float, float, float] | None = None  # the extract's declared box, when it has one

    def __len__(self) -> int:
        return len(self.records)
