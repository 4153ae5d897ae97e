"""The shared representation: any HD map as an AV2 :class:`~smartdata.av2.hd_map.HDMap` plus its georeference.

Readers emit :class:`MapLane` records (native string ids, boundaries in the map's local metric frame,
successors by native id); :func:`build_lane_map` turns them into AV2 :class:`LaneSegment` objects with integer
ids, so ``lane_graph_for_frame`` and ``build_chains`` consume every format unchanged.

- Integer ids: the native ids when they are all integers (Lanelet2), else 1, 2, … in reading order
  (deterministic); ``LaneMap.native_ids`` maps back.
- Links: successors pointing at lanes that are not in the map are dropped (counted); predecessors are the
  reverse of the successors.
- Intersection flag: the map's own when it has one (OpenDRIVE junctions, Apollo junction ids, Autoware
  ``turn_direction``), else derived: a vehicle lane whose centreline crosses another vehicle lane's centreline
  (interiors meet; lanes that only touch at their ends do not count) lies in an intersection.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from shapely import STRtree
from shapely.geometry import LineString

from ..av2.hd_map import HDMap, PedestrianCrossing
from ..av2.lane_segment import LaneSegment, midpoint_line
from ..geometry.polyline import length_m
from .georef import MapGeoref

VEHICLE_TYPES = ("VEHICLE", "BUS")


@dataclass(frozen=True)
class MapLane:
    """One directed lane as a reader sees it (local frame, metres, z = 0 where the map has no heights)."""

    native_id: str
    lane_type: str  # VEHICLE, BUS or BIKE
    left_boundary: np.ndarray  # [N, 3] left in the direction of travel
    right_boundary: np.ndarray  # [M, 3]
    successors: tuple[str, ...] = ()
    left_neighbor: str | None = None  # same direction of travel
    right_neighbor: str | None = None
    is_intersection: bool | None = None  # None: the map does not say; derived from crossings
    centerline: np.ndarray | None = None  # [K, 3] when the map defines it exactly

    def __post_init__(self) -> None:
        for name in ("left_boundary", "right_boundary"):
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < 2 or not np.all(np.isfinite(arr)):
                raise ValueError(f"lane {self.native_id}: {name} must be [N>=2, 3] finite, got {arr.shape}")


@dataclass(frozen=True)
class MapSummary:
    format: str
    lanes: int  # vehicle lanes (VEHICLE, BUS)
    lane_km: float  # summed 2D centreline length of the vehicle lanes
    successors: int  # successor links between vehicle lanes
    bbox_lonlat: tuple[float, float, float, float]  # (west, south, east, north) of the vehicle lanes
    crs: str

    def to_json(self) -> dict:
        return {
            "format": self.format,
            "lanes": self.lanes,
            "lane_km": round(self.lane_km, 4),
            "successors": self.successors,
            "bbox_lonlat": [round(v, 7) for v in self.bbox_lonlat],
            "crs": self.crs,
        }


@dataclass(frozen=True)
class LaneMap:
    """An HD map of any format in the AV2 lane-segment representation, with its georeference."""

    path: str
    format: str  # "lanelet2", "opendrive", "apollo" or "geojson"
    hd_map: HDMap  # local frame, metres: pass it to lane_graph_for_frame / build_chains
    georef: MapGeoref
    native_ids: dict[int, str]  # integer lane id → the map's own id
    sha256: str  # of the file's bytes
    dropped_links: int = 0  # successors naming lanes that are not in the map
    notes: tuple[str, ...] = ()  # what the reader left out and why (reported, never silent)

    @property
    def sha8(self) -> str:
        return self.sha256[:8]

    def vehicle_lanes(self) -> dict[int, LaneSegment]:
        return {k: ls for k, ls in self.hd_map.lane_segments.items() if ls.lane_type in VEHICLE_TYPES}

    def summary(self) -> MapSummary:
        lanes = self.vehicle_lanes()
        km = sum(length_m(ls.centerline()[:, :2]) for ls in lanes.values()) / 1000.0
        succ = sum(1 for ls in lanes.values() for s in ls.successors if s in lanes)
        pts = np.concatenate([np.concatenate([ls.left_boundary, ls.right_boundary]) for ls in lanes.values()])
        lat, lon = self.georef.local_to_wgs84(pts[:, 0], pts[:, 1])
        bbox = (float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max()))
        return MapSummary(self.format, len(lanes), float(km), succ, bbox, self.georef.crs_text)


def bytes_sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _integer_ids(lanes: list[MapLane]) -> dict[str, int]:
    try:
        ids = {ln.native_id: int(ln.native_id) for ln in lanes}
        if len(set(ids.values())) == len(lanes):
            return ids
    except ValueError:
        pass
    return {ln.native_id: k + 1 for k, ln in enumerate(lanes)}


def crossing_flags(centerlines: dict[int, np.ndarray]) -> dict[int, bool]:
    """True for each line whose interior crosses the interior of another line (2D)."""
    keys = list(centerlines)
    geoms = [LineString(centerlines[k][:, :2]) for k in keys]
    tree = STRtree(geoms)
    flags = {k: False for k in keys}
    for i, j in zip(*tree.query(geoms, predicate="crosses")):
        if i != j:
            flags[keys[int(i)]] = True
    return flags


def build_lane_map(
    path: str | Path,
    fmt: str,
    lanes: list[MapLane],
    georef: MapGeoref,
    sha256: str,
    crossings: list[PedestrianCrossing] | None = None,
    notes: tuple[str, ...] = (),
) -> LaneMap:
    """The adapter every reader ends with (ValueError when no lane is left)."""
    if not lanes:
        raise ValueError("the map holds no lanes of type VEHICLE, BUS or BIKE")
    ids = _integer_ids(lanes)
    dropped = 0
    succ: dict[int, list[int]] = {ids[ln.native_id]: [] for ln in lanes}
    for ln in lanes:
        a = ids[ln.native_id]
        for s in ln.successors:
            if s in ids and ids[s] not in succ[a]:
                succ[a].append(ids[s])
            elif s not in ids:
                dropped += 1
    pred: dict[int, list[int]] = {k: [] for k in succ}
    for a, bs in succ.items():
        for b in bs:
            pred[b].append(a)
    unknown = [ln for ln in lanes if ln.lane_type in VEHICLE_TYPES and ln.is_intersection is None]
    derived = crossing_flags({ids[ln.native_id]: _centerline(ln) for ln in unknown}) if unknown else {}
    segments: dict[int, LaneSegment] = {}
    for ln in lanes:
        k = ids[ln.native_id]
        flag = ln.is_intersection if ln.is_intersection is not None else derived.get(k, False)
        segments[k] = LaneSegment(
            id=k,
            lane_type=ln.lane_type,
            is_intersection=bool(flag),
            left_boundary=ln.left_boundary,
            right_boundary=ln.right_boundary,
            left_mark_type="UNKNOWN",
            right_mark_type="UNKNOWN",
            successors=tuple(sorted(succ[k])),
            predecessors=tuple(sorted(pred[k])),
            left_neighbor_id=ids.get(ln.left_neighbor) if ln.left_neighbor else None,
            right_neighbor_id=ids.get(ln.right_neighbor) if ln.right_neighbor else None,
            centerline_given=ln.centerline,
        )
    cross = {c.id: c for c in crossings or []}
    hd_map = HDMap(str(path), segments, {}, cross)
    return LaneMap(str(path), fmt, hd_map, georef, {v: k for k, v in ids.items()}, sha256, dropped, tuple(notes))


def _centerline(ln: MapLane) -> np.ndarray:
    return ln.centerline if ln.centerline is not None else midpoint_line(ln.left_boundary, ln.right_boundary)
