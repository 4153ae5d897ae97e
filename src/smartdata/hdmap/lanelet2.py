"""Lanelet2 maps (OSM XML with WGS84 nodes, Autoware's format) → :class:`~smartdata.hdmap.lane_map.LaneMap`.

- A lanelet is a ``relation`` tagged ``type=lanelet`` with ``left`` and ``right`` way members. As Lanelet2 does,
  the left bound gives the lanelet's direction; the right bound is reversed when its ends lie the other way.
  The centreline is the midline of the two bounds (AV2's rule).
- Types: subtype ``road``, ``highway``, ``play_street`` or none → VEHICLE, ``bus_lane`` → BUS,
  ``bicycle_lane`` → BIKE, ``crosswalk`` → a pedestrian crossing; walkways, stairs, rails and the rest are not
  lanes. A lanelet tagged ``one_way=no`` is passable both ways: it also gives a reversed lane with id ``-id``.
- Connectivity is implicit, as in Lanelet2's routing graph: b succeeds a when b's bounds start at the nodes
  where a's bounds end (left at left, right at right). Left / right neighbours share a bound in the same
  direction of travel.
- Intersection flag: Autoware maps tag intersection lanelets ``turn_direction``; without such tags it is
  derived from crossing centrelines (see :mod:`smartdata.hdmap.lane_map`).
- Heights: a node's ``ele`` tag, else 0. Frame: a transverse Mercator centred on the lanelets' nodes.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from ..av2.hd_map import PedestrianCrossing
from .errors import HDMapError, map_bytes
from .georef import MapGeoref
from .lane_map import LaneMap, MapLane, build_lane_map, bytes_sha256

LANE_TYPE_OF_SUBTYPE = {
    "road": "VEHICLE",
    "highway": "VEHICLE",
    "play_street": "VEHICLE",
    "": "VEHICLE",
    "bus_lane": "BUS",
    "bicycle_lane": "BIKE",
}
CROSSWALK = "crosswalk"


@dataclass
class OsmXml:
    """The parts of an OSM XML file a lanelet reader needs."""

    nodes: dict[int, tuple[float, float, float]] = field(default_factory=dict)  # id → (lat, lon, ele)
    ways: dict[int, list[int]] = field(default_factory=dict)
    relations: list[tuple[int, list[tuple[str, int, str]], dict[str, str]]] = field(default_factory=list)


def parse_osm_xml(data: bytes) -> OsmXml:
    """Stream-parse OSM XML (ET.ParseError on malformed XML, ValueError on bad values or another root)."""
    osm = OsmXml()
    root_tag = None
    for event, elem in ET.iterparse(io.BytesIO(data), events=("start", "end")):
        if event == "start":
            if root_tag is None:
                root_tag = elem.tag
                if root_tag != "osm":
                    raise ValueError(f"the XML root is <{root_tag}>, not <osm>")
            continue
        if elem.tag == "node":
            tags = {t.get("k"): t.get("v") for t in elem.iter("tag")}
            ele = float(tags["ele"]) if tags.get("ele") not in (None, "") else 0.0
            osm.nodes[int(elem.get("id"))] = (float(elem.get("lat")), float(elem.get("lon")), ele)
            elem.clear()
        elif elem.tag == "way":
            osm.ways[int(elem.get("id"))] = [int(nd.get("ref")) for nd in elem.iter("nd")]
            elem.clear()
        elif elem.tag == "relation":
            members = [(m.get("type"), int(m.get("ref")), m.get("role") or "") for m in elem.iter("member")]
            tags = {t.get("k"): t.get("v") for t in elem.iter("tag")}
            osm.relations.append((int(elem.get("id")), members, tags))
            elem.clear()
    return osm


def is_lanelet2_xml(head: bytes) -> bool:
    """Whether the first bytes of a file look like Lanelet2 OSM XML (root ``<osm``, lanelet relations)."""
    text = head.decode("utf-8", errors="replace")
    return "<osm" in text and ("lanelet" in text or "<node" in text)


@dataclass(frozen=True)
class _Lanelet:
    id: int
    lane_type: str | None  # VEHICLE, BUS, BIKE, crosswalk or None
    left_nodes: tuple[int, ...]
    right_nodes: tuple[int, ...]
    one_way: bool
    turn_direction: str | None


def _bound(osm: OsmXml, rel_id: int, members: list[tuple[str, int, str]], role: str) -> list[int]:
    refs = [ref for kind, ref, r in members if kind == "way" and r == role]
    if len(refs) != 1:
        raise ValueError(f"lanelet {rel_id} has {len(refs)} '{role}' way members; it needs exactly one")
    if refs[0] not in osm.ways:
        raise ValueError(f"lanelet {rel_id}: its {role} bound, way {refs[0]}, is not in the file")
    nodes = osm.ways[refs[0]]
    if len(nodes) < 2:
        raise ValueError(f"lanelet {rel_id}: its {role} bound, way {refs[0]}, has {len(nodes)} node(s); no geometry")
    missing = [n for n in nodes if n not in osm.nodes]
    if missing:
        raise ValueError(f"lanelet {rel_id}: way {refs[0]} names node {missing[0]}, which is not in the file")
    return nodes


def lane_type_of(tags: dict[str, str]) -> str | None:
    """VEHICLE, BUS, BIKE, ``crosswalk`` or None (not a lane), after Lanelet2's participant overrides.

    A lanelet with ``participant:*`` tags is open only to the participants tagged ``yes`` (Lanelet2's
    traffic rules): a road lanelet for pedestrians and bicycles is a BIKE lane, for pedestrians only none.
    """
    subtype = tags.get("subtype", "")
    if subtype == CROSSWALK:
        return CROSSWALK
    kind = LANE_TYPE_OF_SUBTYPE.get(subtype)
    allowed = {k.split(":")[1] for k, v in tags.items() if k.startswith("participant:") and v.lower() == "yes"}
    if kind is None or not any(k.startswith("participant:") for k in tags):
        return kind
    if "vehicle" in allowed:
        return kind
    return "BIKE" if "bicycle" in allowed else None


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _lanelets(osm: OsmXml, xy_of: Callable[[list[int]], np.ndarray]) -> list[_Lanelet]:
    """Every lanelet, its bounds oriented as Lanelet2 does: parallel, the left bound on the left."""
    out = []
    for rid, members, tags in osm.relations:
        if tags.get("type") != "lanelet":
            continue
        left, right = _bound(osm, rid, members, "left"), _bound(osm, rid, members, "right")
        a, b = xy_of(left), xy_of(right)
        same = np.linalg.norm(a[0] - b[0]) + np.linalg.norm(a[-1] - b[-1])
        flipped = np.linalg.norm(a[0] - b[-1]) + np.linalg.norm(a[-1] - b[0])
        if flipped < same:
            right, b = right[::-1], b[::-1]
        if _signed_area(np.concatenate([a, b[::-1]])) > 0:  # left forward, right back runs clockwise
            left, right = left[::-1], right[::-1]
        one_way = tags.get("one_way", "yes").lower() not in ("no", "false", "0")
        out.append(_Lanelet(rid, lane_type_of(tags), tuple(left), tuple(right), one_way, tags.get("turn_direction")))
    return out


def _directed(lanelets: list[_Lanelet]) -> list[_Lanelet]:
    """Every lane lanelet in its direction, and reversed (id −id) when it is not one-way."""
    out = []
    for ll in lanelets:
        if ll.lane_type in (None, CROSSWALK):
            continue
        out.append(ll)
        if not ll.one_way:
            out.append(
                _Lanelet(-ll.id, ll.lane_type, ll.right_nodes[::-1], ll.left_nodes[::-1], False, ll.turn_direction)
            )
    return out


def lanelet_successors(lanelets: list[_Lanelet]) -> dict[int, list[int]]:
    """b succeeds a when b's left and right bounds start at the end nodes of a's left and right bounds."""
    starting: dict[tuple[int, int], list[int]] = {}
    for ll in lanelets:
        starting.setdefault((ll.left_nodes[0], ll.right_nodes[0]), []).append(ll.id)
    return {
        ll.id: sorted(b for b in starting.get((ll.left_nodes[-1], ll.right_nodes[-1]), []) if b != -ll.id)
        for ll in lanelets
    }


def read_lanelet2(path: str | Path, data: bytes | None = None) -> LaneMap:
    """Read a Lanelet2 OSM file; :class:`HDMapError` names the file and the problem."""
    p, data = map_bytes(path, data)
    try:
        osm = parse_osm_xml(data)
    except ET.ParseError as exc:
        raise HDMapError(p, f"malformed or truncated Lanelet2 XML ({exc})") from None
    except (ValueError, TypeError) as exc:
        raise HDMapError(p, f"not a Lanelet2 map: {exc}") from None
    try:
        return _to_lane_map(p, osm, bytes_sha256(data))
    except ValueError as exc:
        raise HDMapError(p, f"bad Lanelet2 map: {exc}") from None


def _to_lane_map(p: Path, osm: OsmXml, sha256: str) -> LaneMap:
    if not any(tags.get("type") == "lanelet" for _, _, tags in osm.relations):
        raise ValueError("no relation tagged type=lanelet")
    lla = np.array(list(osm.nodes.values())).reshape(-1, 3)
    lat0 = round(0.5 * (lla[:, 0].min() + lla[:, 0].max()), 6)
    lon0 = round(0.5 * (lla[:, 1].min() + lla[:, 1].max()), 6)
    georef = MapGeoref.local_tmerc(lat0, lon0)
    x, y = georef.wgs84_to_local(lla[:, 0], lla[:, 1])
    xyz_of = dict(zip(osm.nodes, np.stack([x, y, lla[:, 2]], axis=1)))
    line = lambda nodes: np.array([xyz_of[n] for n in nodes])  # noqa: E731
    lanelets = _lanelets(osm, line)

    directed = _directed(lanelets)
    succ = lanelet_successors(directed)
    by_left = {ll.left_nodes: ll.id for ll in directed}
    by_right = {ll.right_nodes: ll.id for ll in directed}
    tagged_turns = any(ll.turn_direction for ll in directed)
    lanes = [
        MapLane(
            native_id=str(ll.id),
            lane_type=cast(str, ll.lane_type),  # _directed keeps the lanelets with a lane type only
            left_boundary=line(ll.left_nodes),
            right_boundary=line(ll.right_nodes),
            successors=tuple(str(s) for s in succ[ll.id]),
            left_neighbor=_str_or_none(by_right.get(ll.left_nodes)),
            right_neighbor=_str_or_none(by_left.get(ll.right_nodes)),
            is_intersection=bool(ll.turn_direction) if tagged_turns else None,
        )
        for ll in directed
    ]
    crossings = [
        PedestrianCrossing(ll.id, line(ll.left_nodes)[[0, -1]], line(ll.right_nodes)[[0, -1]])
        for ll in lanelets
        if ll.lane_type == CROSSWALK
    ]
    subtype_of = {rid: tags.get("subtype", "") for rid, _, tags in osm.relations if tags.get("type") == "lanelet"}
    left_out = Counter(subtype_of[ll.id] for ll in lanelets if ll.lane_type is None)
    notes = tuple(
        f"{n} lanelet(s) of subtype {s!r} are no vehicle or bicycle lane" for s, n in sorted(left_out.items())
    )
    return build_lane_map(p, "lanelet2", lanes, georef, sha256, crossings, notes)


def _str_or_none(v: int | None) -> str | None:
    return None if v is None else str(v)
