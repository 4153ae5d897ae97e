"""Apollo HD maps (``base_map.bin``, one serialized ``apollo.hdmap.Map``) → :class:`~smartdata.hdmap.lane_map.LaneMap`.

- Frame: the map's projected coordinates as they are (metres, the header's PROJ ``projection``, usually UTM).
- Lanes: CITY_DRIVING → VEHICLE, BIKING → BIKE; other types are not lanes. The centreline is the
  concatenation of the central curve's line segments (consecutive duplicate points dropped); the boundaries are
  the left / right boundary curves, or the centreline itself where the map has none.
- Links: successor and predecessor ids (merged, see :mod:`smartdata.hdmap.lane_map`); neighbours: the first
  forward neighbour on each side.
- Intersection flag: a lane with a ``junction_id``; in maps without any junction id it is derived from
  crossing centrelines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf.message import DecodeError

from .apollo_proto import lane_type_name, message_classes
from .errors import HDMapError, map_bytes
from .georef import MapGeoref
from .lane_map import LaneMap, MapLane, build_lane_map, bytes_sha256

LANE_TYPES = {"CITY_DRIVING": "VEHICLE", "BIKING": "BIKE"}


# The messages are built at run time from the embedded descriptor (``apollo_proto``): their fields are unknown to a
# type checker, hence Any for a message.


def parse_apollo_map(data: bytes) -> Any:
    """The Map message (DecodeError when the bytes are not protobuf wire format of a Map)."""
    msg = message_classes()["Map"]()
    msg.ParseFromString(data)
    return msg


def looks_like_apollo_map(msg: Any) -> bool:
    return msg.HasField("header") and len(msg.lane) > 0


def _curve_points(curve: Any) -> np.ndarray:
    pts = [(p.x, p.y, p.z) for seg in curve.segment for p in seg.line_segment.point]
    arr = np.array(pts, dtype=np.float64).reshape(-1, 3)
    if len(arr) > 1:
        keep = np.concatenate([[True], np.any(np.abs(np.diff(arr, axis=0)) > 1e-9, axis=1)])
        arr = arr[keep]
    return arr


def read_apollo(path: str | Path, data: bytes | None = None) -> LaneMap:
    """Read an Apollo ``base_map.bin``; :class:`HDMapError` names the file and the problem."""
    p, data = map_bytes(path, data)
    try:
        msg = parse_apollo_map(data)
    except (DecodeError, RuntimeError, ValueError) as exc:
        raise HDMapError(p, f"not an Apollo map: the bytes are not a protobuf Map message ({exc})") from None
    if not msg.HasField("header"):
        raise HDMapError(p, "not an Apollo map: no header")
    proj = msg.header.projection.proj.strip()
    if not proj:
        raise HDMapError(p, "the Apollo header has no projection: the map cannot be placed on the earth")
    try:
        georef = MapGeoref(proj)
    except ValueError as exc:
        raise HDMapError(p, f"bad Apollo header projection: {exc}") from None
    has_junctions = any(ln.HasField("junction_id") and ln.junction_id.id for ln in msg.lane)
    lanes, skipped = [], 0
    for ln in msg.lane:
        kind = LANE_TYPES.get(lane_type_name(ln.type))
        if kind is None:
            skipped += 1
            continue
        centre = _curve_points(ln.central_curve)
        if len(centre) < 2:
            raise HDMapError(p, f"lane {ln.id.id!r} has no geometry: its central curve has {len(centre)} point(s)")
        left = _curve_points(ln.left_boundary.curve) if ln.HasField("left_boundary") else centre
        right = _curve_points(ln.right_boundary.curve) if ln.HasField("right_boundary") else centre
        left = left if len(left) >= 2 else centre
        right = right if len(right) >= 2 else centre
        succ = {i.id for i in ln.successor_id}
        lanes.append(
            MapLane(
                native_id=ln.id.id,
                lane_type=kind,
                left_boundary=left,
                right_boundary=right,
                centerline=centre,
                successors=tuple(sorted(succ)),
                left_neighbor=ln.left_neighbor_forward_lane_id[0].id if ln.left_neighbor_forward_lane_id else None,
                right_neighbor=ln.right_neighbor_forward_lane_id[0].id if ln.right_neighbor_forward_lane_id else None,
                is_intersection=bool(ln.HasField("junction_id") and ln.junction_id.id) if has_junctions else None,
            )
        )
    pred_links = {(i.id, ln.id.id) for ln in msg.lane for i in ln.predecessor_id}
    by_id = {ln.native_id: ln for ln in lanes}
    for a, b in sorted(pred_links):  # a predecessor stated only on the later lane is a successor of the earlier
        if a in by_id and b in by_id and b not in by_id[a].successors:
            la = by_id[a]
            by_id[a] = MapLane(
                la.native_id,
                la.lane_type,
                la.left_boundary,
                la.right_boundary,
                tuple(sorted(la.successors + (b,))),
                la.left_neighbor,
                la.right_neighbor,
                la.is_intersection,
                la.centerline,
            )
    lanes = [by_id[ln.native_id] for ln in lanes]
    notes = (f"{skipped} lane(s) of other types (sidewalk, parking, shoulder, none) are not lanes",) if skipped else ()
    try:
        return build_lane_map(p, "apollo", lanes, georef, bytes_sha256(data), notes=notes)
    except ValueError as exc:
        raise HDMapError(p, f"bad Apollo map: {exc}") from None
