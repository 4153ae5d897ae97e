"""ASAM OpenDRIVE 1.4–1.8 (``.xodr``) → :class:`~smartdata.hdmap.lane_map.LaneMap`.

- Frame: the file's inertial frame; the header's ``geoReference`` (PROJ string, WKT or EPSG code) and optional
  ``<offset x y hdg>`` (projected = R(hdg)·local + (x, y)) place it on the earth. A map without a
  geoReference cannot become training data and is an error.
- Reference line: the planView geometries (:mod:`smartdata.hdmap.opendrive_geometry`), sampled every
  ``SAMPLE_M`` metres and at every lane-section boundary. Height: the elevation profile (superelevation and
  lateral shape are not read).
- Lanes: in each lane section, lane borders are offsets t from the reference line: the centre lane lies at
  ``laneOffset(s)``, each lane's outer border at its inner border ± ``width(ds)`` (left +, right −; ds from the
  section start and the width record's ``sOffset``). A lane's centreline is the mean of its borders. Kept
  types: driving, entry, exit, onRamp, offRamp, connectingRamp, slipLane → VEHICLE; bus → BUS; biking → BIKE.
- Direction (right-hand traffic): right lanes (negative id) run along s, left lanes (positive id) against it;
  ``rule="LHT"`` on the road swaps the two. Left / right boundaries are in the direction of travel.
- Links: lane links inside a road (between sections), lane links to the predecessor / successor road (at its
  ``contactPoint`` start or end) and junction connections (incoming road → connecting road lane links) give
  contacts between lane ends; b succeeds a when a contact joins the end of a (in its direction of travel) to
  the start of b. Lanes of roads inside a junction (``junction`` ≠ −1) are intersection lanes.
- Ids: ``<road>_<section index>_<lane id>``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import HDMapError, map_bytes
from .georef import MapGeoref
from .lane_map import LaneMap, MapLane, build_lane_map, bytes_sha256
from .opendrive_geometry import PlanGeometry, Poly3, ReferenceLine, piecewise_poly3

SAMPLE_M = 0.5
LANE_TYPES = {
    "driving": "VEHICLE",
    "entry": "VEHICLE",
    "exit": "VEHICLE",
    "onramp": "VEHICLE",
    "offramp": "VEHICLE",
    "connectingramp": "VEHICLE",
    "sliplane": "VEHICLE",
    "bus": "BUS",
    "biking": "BIKE",
}
MIN_WIDTH_M = 0.01  # a lane never wider than this is a placeholder, not a lane

LaneKey = tuple[str, int, int]  # (road id, section index, lane id)


def _f(elem: ET.Element, name: str, default: float | None = None) -> float:
    v = elem.get(name)
    if v is None:
        if default is None:
            raise ValueError(f"<{elem.tag}> lacks the attribute {name!r}")
        return default
    return float(v)


def _i(elem: ET.Element, name: str) -> int:
    """An integer attribute that must be there (a lane id, a lane link's end)."""
    v = elem.get(name)
    if v is None:
        raise ValueError(f"<{elem.tag}> lacks the attribute {name!r}")
    return int(v)


def _poly(elem: ET.Element, s_name: str = "s") -> Poly3:
    return Poly3(_f(elem, s_name, 0.0), _f(elem, "a", 0.0), _f(elem, "b", 0.0), _f(elem, "c", 0.0), _f(elem, "d", 0.0))


def _geometry(g: ET.Element) -> PlanGeometry:
    s, x, y, hdg, length = (_f(g, k) for k in ("s", "x", "y", "hdg", "length"))
    child = next(iter(g), None)
    if child is None:
        raise ValueError(f"planView geometry at s={s} has no shape element")
    kind = child.tag
    if kind == "arc":
        params: tuple[float, ...] = (_f(child, "curvature"),)
    elif kind == "spiral":
        params = (_f(child, "curvStart"), _f(child, "curvEnd"))
    elif kind == "poly3":
        params = tuple(_f(child, k, 0.0) for k in "abcd")
    elif kind == "paramPoly3":
        params = tuple(_f(child, k, 0.0) for k in ("aU", "bU", "cU", "dU", "aV", "bV", "cV", "dV"))
        params += (1.0 if child.get("pRange", "arcLength") == "normalized" else 0.0,)
    else:
        params = ()
    return PlanGeometry(s, x, y, hdg, length, kind, params)


@dataclass(frozen=True)
class _Link:
    element_type: str  # road or junction
    element_id: str
    contact_point: str | None  # start or end (roads)


@dataclass(frozen=True)
class _Lane:
    id: int
    type: str
    widths: tuple[Poly3, ...]  # s_m = sOffset from the section start
    predecessors: tuple[int, ...]
    successors: tuple[int, ...]


@dataclass(frozen=True)
class _Section:
    s_m: float
    lanes: tuple[_Lane, ...]  # left and right lanes (not the centre lane)


@dataclass(frozen=True)
class _Road:
    id: str
    length_m: float
    junction: str
    lht: bool
    predecessor: _Link | None
    successor: _Link | None
    plan: ReferenceLine
    elevation: tuple[Poly3, ...]
    lane_offset: tuple[Poly3, ...]
    sections: tuple[_Section, ...]

    def section_range(self, k: int) -> tuple[float, float]:
        s1 = self.sections[k + 1].s_m if k + 1 < len(self.sections) else self.length_m
        return self.sections[k].s_m, max(s1, self.sections[k].s_m)

    def along_s(self, lane_id: int) -> bool:
        """Whether traffic on this lane moves in the direction of increasing s."""
        return (lane_id < 0) != self.lht


def _link(elem: ET.Element | None) -> _Link | None:
    element_id = elem.get("elementId") if elem is not None else None
    if elem is None or element_id is None:
        return None
    return _Link(elem.get("elementType", "road"), element_id, elem.get("contactPoint"))


def _lane(elem: ET.Element) -> _Lane:
    link = elem.find("link")
    ids = lambda tag: tuple(_i(e, "id") for e in (link.findall(tag) if link is not None else []))  # noqa: E731
    widths = tuple(sorted((_poly(w, "sOffset") for w in elem.findall("width")), key=lambda p: p.s_m))
    return _Lane(_i(elem, "id"), elem.get("type", "none"), widths, ids("predecessor"), ids("successor"))


def _road(elem: ET.Element) -> _Road:
    rid = elem.get("id")
    if rid is None:
        raise ValueError("a <road> has no id")
    plan = elem.find("planView")
    geoms = [_geometry(g) for g in (plan.findall("geometry") if plan is not None else [])]
    if not geoms:
        raise ValueError(f"road {rid} has no planView geometry")
    lanes = elem.find("lanes")
    if lanes is None or lanes.find("laneSection") is None:
        raise ValueError(f"road {rid} has no lane section")
    sections = []
    for sec in sorted(lanes.findall("laneSection"), key=lambda e: _f(e, "s", 0.0)):
        members = [_lane(ln) for side in ("left", "right") for part in sec.findall(side) for ln in part.findall("lane")]
        sections.append(_Section(_f(sec, "s", 0.0), tuple(members)))
    link = elem.find("link")
    elev = elem.find("elevationProfile")
    return _Road(
        id=rid,
        length_m=_f(elem, "length"),
        junction=elem.get("junction", "-1"),
        lht=elem.get("rule") == "LHT",
        predecessor=_link(link.find("predecessor")) if link is not None else None,
        successor=_link(link.find("successor")) if link is not None else None,
        plan=ReferenceLine(tuple(sorted(geoms, key=lambda g: g.s_m))),
        elevation=tuple(
            sorted((_poly(e) for e in (elev.findall("elevation") if elev is not None else [])), key=lambda p: p.s_m)
        ),
        lane_offset=tuple(sorted((_poly(e) for e in lanes.findall("laneOffset")), key=lambda p: p.s_m)),
        sections=tuple(sections),
    )


def _georef(root: ET.Element) -> MapGeoref:
    header = root.find("header")
    text = (header.findtext("geoReference") or "").strip() if header is not None else ""
    if not text or header is None:  # no header: no text
        raise ValueError("the header has no <geoReference>: the map cannot be placed on the earth")
    off = header.find("offset")
    if off is None:
        return MapGeoref(text)
    return MapGeoref(text, _f(off, "x", 0.0), _f(off, "y", 0.0), _f(off, "hdg", 0.0))


def _border_t(road: _Road, k: int, s: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """(inner t, outer t) of every lane of section k at stations s."""
    s0 = road.sections[k].s_m
    centre = piecewise_poly3(list(road.lane_offset), s)
    out = {}
    for sign in (1, -1):
        inner = centre
        for ln in sorted((ln for ln in road.sections[k].lanes if np.sign(ln.id) == sign), key=lambda ln: abs(ln.id)):
            outer = inner + sign * piecewise_poly3(list(ln.widths), s - s0)
            out[ln.id] = (inner, outer)
            inner = outer
    return out


def _section_lanes(road: _Road, k: int) -> list[MapLane]:
    a, b = road.section_range(k)
    n = max(2, int(math.ceil((b - a) / SAMPLE_M)) + 1)
    s = np.linspace(a, b, n)
    x, y, h = road.plan.evaluate(s)
    z = piecewise_poly3(list(road.elevation), s)
    nx, ny = -np.sin(h), np.cos(h)
    at = lambda t: np.stack([x + t * nx, y + t * ny, z], axis=1)  # noqa: E731
    lanes = []
    kept = {ln.id for ln in road.sections[k].lanes if ln.type.lower() in LANE_TYPES}
    for lane_id, (inner, outer) in _border_t(road, k, s).items():
        ln = next(ln for ln in road.sections[k].lanes if ln.id == lane_id)
        if lane_id not in kept or np.max(np.abs(outer - inner)) < MIN_WIDTH_M:
            continue
        left, right, centre = at(inner), at(outer), at(0.5 * (inner + outer))
        if not road.along_s(lane_id):
            left, right, centre = left[::-1], right[::-1], centre[::-1]
        if road.lht:  # travelling the other way round the reference line, the inner border is on the right
            left, right = right, left
        inward = 1 if lane_id < 0 else -1  # the id one step towards the reference line
        nb = lambda i: _lane_id(road.id, k, i) if i in kept and i * lane_id > 0 else None  # noqa: E731
        towards_ref, away = nb(lane_id + inward), nb(lane_id - inward)
        lanes.append(
            MapLane(
                native_id=_lane_id(road.id, k, lane_id),
                lane_type=LANE_TYPES[ln.type.lower()],
                left_boundary=left,
                right_boundary=right,
                centerline=centre,
                left_neighbor=away if road.lht else towards_ref,
                right_neighbor=towards_ref if road.lht else away,
                is_intersection=road.junction not in ("-1", ""),
            )
        )
    return lanes


def _lane_id(road: str, k: int, lane: int) -> str:
    return f"{road}_{k}_{lane}"


# a junction's connection: incoming road, connecting road (None: the attribute is missing), contact point, lane links
_Connection = tuple[str | None, str | None, str, list[tuple[int, int]]]
_LaneEnd = tuple[str, int, int, str]  # (road, section, lane, 'start'|'end')


def _contacts(
    roads: dict[str, _Road], junctions: dict[str | None, list[_Connection]]
) -> list[tuple[_LaneEnd, _LaneEnd]]:
    """Pairs of touching lane ends ((road, section, lane, 'start'|'end'), …)."""
    out: list[tuple[_LaneEnd, _LaneEnd]] = []

    def end_of(road: _Road, cp: str | None) -> int:
        return 0 if cp == "start" else len(road.sections) - 1

    for r in roads.values():
        last = len(r.sections) - 1
        for k, sec in enumerate(r.sections):
            for ln in sec.lanes:
                if k < last:
                    out += [((r.id, k, ln.id, "end"), (r.id, k + 1, m, "start")) for m in ln.successors]
                if k > 0:
                    out += [((r.id, k, ln.id, "start"), (r.id, k - 1, m, "end")) for m in ln.predecessors]
        for link, k, end, ids_of in (
            (r.successor, last, "end", lambda ln: ln.successors),
            (r.predecessor, 0, "start", lambda ln: ln.predecessors),
        ):
            if link is None or link.element_type != "road" or link.element_id not in roads:
                continue
            q = roads[link.element_id]
            cp = link.contact_point or "start"
            for ln in r.sections[k].lanes:
                out += [((r.id, k, ln.id, end), (q.id, end_of(q, cp), m, cp)) for m in ids_of(ln)]
    for jid, connections in junctions.items():
        for incoming, connecting, cp, lane_links in connections:
            if incoming is None or connecting is None or incoming not in roads or connecting not in roads:
                continue
            i, c = roads[incoming], roads[connecting]
            if _is_junction(i.successor, jid):
                k, end = len(i.sections) - 1, "end"
            elif _is_junction(i.predecessor, jid):
                k, end = 0, "start"
            else:
                continue
            out += [((incoming, k, f, end), (connecting, end_of(c, cp), t, cp)) for f, t in lane_links]
    return out


def _is_junction(link: _Link | None, junction_id: str | None) -> bool:
    return link is not None and link.element_type == "junction" and link.element_id == junction_id


def _successors(roads: dict[str, _Road], contacts: list[tuple[_LaneEnd, _LaneEnd]]) -> dict[str, set[str]]:
    succ: dict[str, set[str]] = {}
    for a, b in contacts:
        for (ra, ka, la, ea), (rb, kb, lb, eb) in ((a, b), (b, a)):
            ends_here = ea == ("end" if roads[ra].along_s(la) else "start")
            starts_there = eb == ("start" if roads[rb].along_s(lb) else "end")
            if ends_here and starts_there:
                succ.setdefault(_lane_id(ra, ka, la), set()).add(_lane_id(rb, kb, lb))
    return succ


def read_opendrive(path: str | Path, data: bytes | None = None) -> LaneMap:
    """Read an OpenDRIVE file; :class:`HDMapError` names the file and the problem."""
    p, data = map_bytes(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise HDMapError(p, f"malformed or truncated OpenDRIVE XML ({exc})") from None
    if root.tag != "OpenDRIVE":
        raise HDMapError(p, f"not an OpenDRIVE map: the XML root is <{root.tag}>")
    try:
        georef = _georef(root)
        roads = {r.id: r for r in (_road(e) for e in root.findall("road"))}
        if not roads:
            raise ValueError("no <road>")
        junctions = {
            j.get("id"): [
                (
                    c.get("incomingRoad"),
                    c.get("connectingRoad"),
                    c.get("contactPoint", "start"),
                    [(_i(ll, "from"), _i(ll, "to")) for ll in c.findall("laneLink")],
                )
                for c in j.findall("connection")
            ]
            for j in root.findall("junction")
        }
        lanes = [ln for r in roads.values() for k in range(len(r.sections)) for ln in _section_lanes(r, k)]
        succ = _successors(roads, _contacts(roads, junctions))
        kept = {ln.native_id for ln in lanes}
        succ = {a: {b for b in bs if b in kept} for a, bs in succ.items()}
        lanes = [
            MapLane(
                ln.native_id,
                ln.lane_type,
                ln.left_boundary,
                ln.right_boundary,
                tuple(sorted(succ.get(ln.native_id, ()))),
                ln.left_neighbor,
                ln.right_neighbor,
                ln.is_intersection,
                ln.centerline,
            )
            for ln in lanes
        ]
        return build_lane_map(p, "opendrive", lanes, georef, bytes_sha256(data))
    except (ValueError, TypeError, KeyError, StopIteration) as exc:
        raise HDMapError(p, f"bad OpenDRIVE map: {exc}") from None
