"""Lane-graph GeoJSON (a directed lane graph drawn over imagery) → :class:`~smartdata.hdmap.lane_map.LaneMap`.

The format (RFC 7946, WGS84): a ``FeatureCollection`` whose every Feature is one directed lane,

- ``geometry``: a ``LineString`` of ``[lon, lat]`` (or ``[lon, lat, z]``, metres) in the direction of travel;
- ``properties.id``: an integer or string, unique in the file;
- ``properties.successors``: the ids of the lanes that start where this one ends (``[]`` for none);
- ``properties.kind`` (optional): ``"link"``, a lane inside an intersection (a turning or connecting lane), or
  ``"way"``, a lane along a road. Lanes without ``kind`` get the derived flag (crossing centrelines,
  :mod:`smartdata.hdmap.lane_map`). Other properties are ignored.

Every lane is a VEHICLE lane; its centreline is the LineString itself (consecutive repeated positions dropped).
The file has no lane widths: the boundaries, used to draw the map and render simulated imagery, are the
centreline shifted ``LANE_HALF_WIDTH_M`` to either side (a note says so). Frame: a transverse Mercator centred
on the lanes' bounding box, as for Lanelet2 maps. Anything else is malformed and refuses the whole file with one
:class:`HDMapError` naming the file, the feature and the problem: bad JSON, not a FeatureCollection, a feature
that is not a LineString or has fewer than two distinct positions, a missing or repeated id, successors that
are not a list or name no lane of the file, an unknown ``kind``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..sim.world_map import offset_polyline
from .errors import HDMapError, map_bytes
from .georef import MapGeoref
from .lane_map import LaneMap, MapLane, build_lane_map, bytes_sha256

FORMAT = "geojson"
LANE_HALF_WIDTH_M = 1.75
KINDS = {"link": True, "way": False}  # kind → is_intersection


def _where(k: int, lane_id: object = None) -> str:
    return f"feature {k}" + (f" (id {lane_id!r})" if lane_id is not None else "")


def _positions(k: int, lane_id: object, geometry: object) -> np.ndarray:
    """``[N, 3]`` lon, lat, z of a LineString (ValueError naming the feature)."""
    if not isinstance(geometry, dict) or geometry.get("type") is None:
        raise ValueError(f"{_where(k, lane_id)} has no geometry: every feature is one lane, a LineString")
    if geometry["type"] != "LineString":
        raise ValueError(
            f"{_where(k, lane_id)} is a {geometry['type']}, not a LineString: every feature is one directed lane"
        )
    coords = geometry.get("coordinates")
    if not isinstance(coords, list) or not coords:
        raise ValueError(f"{_where(k, lane_id)}: its LineString has no coordinates")
    rows = []
    for pos in coords:
        ok = isinstance(pos, list) and len(pos) in (2, 3)
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in pos)
        if not ok:
            raise ValueError(f"{_where(k, lane_id)}: position {pos!r} is not [lon, lat] or [lon, lat, z] numbers")
        if not (-180.0 <= pos[0] <= 180.0 and -90.0 <= pos[1] <= 90.0):
            raise ValueError(f"{_where(k, lane_id)}: position {pos!r} is not [lon, lat] in degrees (RFC 7946 order)")
        rows.append([float(pos[0]), float(pos[1]), float(pos[2]) if len(pos) == 3 else 0.0])
    arr = np.array(rows)
    keep = np.concatenate([[True], np.any(np.abs(np.diff(arr[:, :2], axis=0)) > 0, axis=1)])
    arr = arr[keep]
    if len(arr) < 2:
        raise ValueError(f"{_where(k, lane_id)}: its LineString has fewer than two distinct positions")
    return arr


def _lane_records(doc: object) -> list[tuple[str, np.ndarray, tuple[str, ...], bool | None]]:
    """(id, lon/lat/z [N, 3], successor ids, is_intersection) per feature (ValueError for a malformed file)."""
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        kind = doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"not a lane-graph GeoJSON: a FeatureCollection is expected, this is a {kind}")
    features = doc.get("features")
    if not isinstance(features, list) or not features:
        raise ValueError("the FeatureCollection holds no features (lanes)")
    out: list[tuple[str, np.ndarray, tuple[str, ...], bool | None]] = []
    seen: set[str] = set()
    for k, feat in enumerate(features):
        props = feat.get("properties") if isinstance(feat, dict) else None
        if not isinstance(props, dict):
            raise ValueError(f"{_where(k)} has no properties (id, successors)")
        lane_id = props.get("id")
        if not isinstance(lane_id, (int, str)) or isinstance(lane_id, bool) or lane_id == "":
            raise ValueError(f"{_where(k)} has no properties.id (an integer or string)")
        if str(lane_id) in seen:
            raise ValueError(f"{_where(k, lane_id)}: the id is used by another lane; ids must be unique")
        seen.add(str(lane_id))
        succ = props.get("successors")
        if not isinstance(succ, list) or not all(isinstance(s, (int, str)) and not isinstance(s, bool) for s in succ):
            raise ValueError(f"{_where(k, lane_id)}: properties.successors must be a list of lane ids, got {succ!r}")
        kind = props.get("kind")
        if kind is not None and kind not in KINDS:
            raise ValueError(f"{_where(k, lane_id)}: properties.kind {kind!r} is neither 'link' nor 'way'")
        positions = _positions(k, lane_id, feat.get("geometry"))
        out.append((str(lane_id), positions, tuple(str(s) for s in succ), None if kind is None else KINDS[kind]))
    for lane_id, _, succ, _ in out:
        missing = [s for s in succ if s not in seen]
        if missing:
            raise ValueError(f"lane {lane_id!r} names successor {missing[0]!r}, which is no lane of the file")
    return out


def read_lane_geojson(path: str | Path, data: bytes | None = None) -> LaneMap:
    """Read a lane-graph GeoJSON; :class:`HDMapError` names the file and the problem."""
    p, data = map_bytes(path, data)
    try:
        doc = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HDMapError(p, f"malformed JSON ({exc})") from None
    try:
        records = _lane_records(doc)
    except ValueError as exc:
        raise HDMapError(p, f"bad lane-graph GeoJSON: {exc}") from None
    lonlat = np.concatenate([r[1][:, :2] for r in records])
    lon0 = round(0.5 * float(lonlat[:, 0].min() + lonlat[:, 0].max()), 6)
    lat0 = round(0.5 * float(lonlat[:, 1].min() + lonlat[:, 1].max()), 6)
    georef = MapGeoref.local_tmerc(lat0, lon0)
    lanes = []
    for lane_id, pos, succ, is_intersection in records:
        x, y = georef.wgs84_to_local(pos[:, 1], pos[:, 0])
        centre = np.stack([x, y, pos[:, 2]], axis=1)
        lanes.append(
            MapLane(
                native_id=lane_id,
                lane_type="VEHICLE",
                left_boundary=_shifted(centre, LANE_HALF_WIDTH_M),
                right_boundary=_shifted(centre, -LANE_HALF_WIDTH_M),
                successors=succ,
                is_intersection=is_intersection,
                centerline=centre,
            )
        )
    notes = (f"centrelines only: boundaries drawn {LANE_HALF_WIDTH_M} m to either side (no lane widths in the file)",)
    return build_lane_map(p, FORMAT, lanes, georef, bytes_sha256(data), notes=notes)


def _shifted(centre: np.ndarray, d_m: float) -> np.ndarray:
    xy = offset_polyline(centre[:, :2], d_m)
    return np.concatenate([xy, centre[:, 2:3]], axis=1)
