"""Road attributes from OSM tags: road class, lane count, one-way, and the kept extras.

Road class: the 8-way grouping of ``highway`` values used by SMERF-style SD encoders (raw value kept):

    0 highway      motorway, trunk and their links
    1 primary      primary, primary_link
    2 secondary    secondary, secondary_link
    3 tertiary     tertiary, tertiary_link
    4 residential  residential, living_street, unclassified, road
    5 service      service, busway, bus_guideway
    6 pedestrian   pedestrian, footway, path, cycleway, steps, track, bridleway, corridor
    7 other        anything else

Lanes: ``"2"`` → 2, ``"2;3"`` → 3 (largest), ``"2.5"`` → 2 (floor, at least 1), missing or junk → −1;
when ``lanes`` is missing, ``lanes:forward`` + ``lanes:backward`` (+ ``lanes:both_ways``) if present.
One-way: ``yes``/``true``/``1`` → forward; ``-1``/``reverse`` → reversed polyline; ``no``/``false``/``0`` →
two-way; without a tag, one-way is implied for ``highway=motorway`` and ``junction=roundabout``/``circular``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .road import RoadRecord

ROAD_CLASSES = ("highway", "primary", "secondary", "tertiary", "residential", "service", "pedestrian", "other")
_CLASS_OF = {
    **{v: 0 for v in ("motorway", "motorway_link", "trunk", "trunk_link")},
    **{v: 1 for v in ("primary", "primary_link")},
    **{v: 2 for v in ("secondary", "secondary_link")},
    **{v: 3 for v in ("tertiary", "tertiary_link")},
    **{v: 4 for v in ("residential", "living_street", "unclassified", "road")},
    **{v: 5 for v in ("service", "busway", "bus_guideway")},
    **{v: 6 for v in ("pedestrian", "footway", "path", "cycleway", "steps", "track", "bridleway", "corridor")},
}

DRIVABLE_HIGHWAYS = frozenset(
    {
        "motorway",
        "motorway_link",
        "trunk",
        "trunk_link",
        "primary",
        "primary_link",
        "secondary",
        "secondary_link",
        "tertiary",
        "tertiary_link",
        "residential",
        "living_street",
        "unclassified",
        "road",
        "service",
        "busway",
    }
)

_NUMBER = re.compile(r"\d+(?:\.\d+)?")


def road_class_index(highway: str) -> int:
    return _CLASS_OF.get(highway, 7)


def parse_lanes(value: str | None) -> int:
    """Robust OSM lane count: the largest number in the value, floored, at least 1; −1 when unknown."""
    if value is None:
        return -1
    nums = [float(x) for x in _NUMBER.findall(str(value))]
    if not nums:
        return -1
    n = int(math.floor(max(nums)))
    return max(1, min(n, 16))


def lanes_from_tags(tags: dict[str, str]) -> int:
    n = parse_lanes(tags.get("lanes"))
    if n != -1:
        return n
    parts = [parse_lanes(tags.get(k)) for k in ("lanes:forward", "lanes:backward", "lanes:both_ways")]
    parts = [p for p in parts if p > 0]
    return sum(parts) if parts else -1


def oneway_direction(tags: dict[str, str]) -> int:
    """+1 one-way along the polyline, −1 one-way against it, 0 two-way."""
    v = (tags.get("oneway") or "").strip().lower()
    if v in ("yes", "true", "1"):
        return 1
    if v in ("-1", "reverse"):
        return -1
    if v in ("no", "false", "0", "reversible", "alternating"):
        return 0
    if tags.get("highway") == "motorway" or tags.get("junction") in ("roundabout", "circular"):
        return 1
    return 0


@dataclass(frozen=True)
class RoadAttributes:
    highway: str
    road_class: str
    road_class_index: int
    lanes: int  # −1 unknown
    lanes_forward: int  # −1 unknown
    lanes_backward: int  # −1 unknown
    oneway: bool
    name: str
    bridge: bool
    tunnel: bool
    layer: int

    @classmethod
    def from_tags(cls, tags: dict[str, str]) -> "RoadAttributes":
        hw = tags.get("highway", "")
        idx = road_class_index(hw)
        try:
            layer = int(float(tags.get("layer", "0")))
        except ValueError:
            layer = 0
        return cls(
            highway=hw,
            road_class=ROAD_CLASSES[idx],
            road_class_index=idx,
            lanes=lanes_from_tags(tags),
            lanes_forward=parse_lanes(tags.get("lanes:forward")),
            lanes_backward=parse_lanes(tags.get("lanes:backward")),
            oneway=oneway_direction(tags) != 0,
            name=tags.get("name", ""),
            bridge=tags.get("bridge", "no") not in ("no", ""),
            tunnel=tags.get("tunnel", "no") not in ("no", ""),
            layer=layer,
        )


def directed_polyline(record: RoadRecord) -> np.ndarray:
    """The way's polyline in travel direction: reversed for ``oneway=-1``."""
    return record.lonlat_deg[::-1].copy() if oneway_direction(record.tags) == -1 else record.lonlat_deg


def highway_filter(spec: str) -> frozenset[str] | None:
    """``"drivable"`` → the drivable highway values, ``"all"`` → None (no filter), else a comma list."""
    if spec == "all":
        return None
    if spec == "drivable":
        return DRIVABLE_HIGHWAYS
    return frozenset(v.strip() for v in spec.split(",") if v.strip())
