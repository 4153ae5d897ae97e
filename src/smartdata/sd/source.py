"""Opening an SD source by name: an OSM file path, or ``overpass[:URL]``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..geometry.region import DEFAULT_REGION
from ..retry_policy import RetryPolicy
from .osm_file import read_osm_file
from .overpass import DEFAULT_OVERPASS_URL, OverpassSource
from .road import RoadSet

# A frame's footprint reaches √(50² + 25²) ≈ 55.9 m from the ego; query this far around each frame.
FOOTPRINT_RADIUS_M = DEFAULT_REGION.footprint_radius_m
_CELL_DEG = 0.01  # Overpass queries are grouped on a 0.01° grid (about 1 km)


def is_overpass(spec: str) -> bool:
    return spec == "overpass" or spec.startswith("overpass:")


def overpass_url(spec: str) -> str:
    return spec.split(":", 1)[1] if spec.startswith("overpass:") else DEFAULT_OVERPASS_URL


def load_roads_for_points(
    spec: str,
    lat_deg: np.ndarray,
    lon_deg: np.ndarray,
    margin_m: float = 0.0,
    cache_dir: str | Path = "cache/overpass",
    cache_only: bool = False,
    max_attempts: int = 6,
) -> RoadSet:
    """Roads from a file (whole file) or from Overpass (one bbox query per 0.01° cell the frames touch)."""
    if not is_overpass(spec):
        if spec.startswith("http"):
            raise ConfigError(f"SD source {spec!r}: use overpass:{spec} for an Overpass URL, or a local OSM file")
        return read_osm_file(spec)
    src = OverpassSource(
        url=overpass_url(spec),
        cache_dir=Path(cache_dir),
        cache_only=cache_only,
        policy=RetryPolicy(max_attempts=max_attempts),
    )
    reach_deg = (FOOTPRINT_RADIUS_M + margin_m) / 111_000.0
    cells = sorted({(int(np.floor(la / _CELL_DEG)), int(np.floor(lo / _CELL_DEG))) for la, lo in zip(lat_deg, lon_deg)})
    records, skipped, seen = [], [], set()
    for ci, cj in cells:
        lat_hi = max(abs(ci * _CELL_DEG), abs((ci + 1) * _CELL_DEG))
        reach_lon = reach_deg / max(np.cos(np.radians(lat_hi)), 0.05)
        s, w = ci * _CELL_DEG - reach_deg, cj * _CELL_DEG - reach_lon
        n, e = (ci + 1) * _CELL_DEG + reach_deg, (cj + 1) * _CELL_DEG + reach_lon
        rs = src.fetch_bbox(s, w, n, e)
        for r in rs.records:
            if r.way_id not in seen:
                seen.add(r.way_id)
                records.append(r)
        skipped.extend(rs.skipped)
    return RoadSet(records, skipped, f"overpass:{src.url}")
