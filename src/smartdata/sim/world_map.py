"""From a road network to an AV2 vector map: lane segments with boundaries and mark types, successors,
intersection connectors, turn pockets, bike lanes, drivable areas and pedestrian crossings.

Right-hand traffic. Lanes are offsets of the street polyline (left positive, relative to a → b);
streets are trimmed around every node by the intersection radius, and each lane is cut into segments
of at most ``SEGMENT_M``. At a node, arriving lanes are joined to departing lanes by cubic Bézier
connectors: straight i → i, right turns from the rightmost lane, left turns from the leftmost lane or
the left-turn pocket; no U-turns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from shapely.geometry import MultiPoint, Polygon

from ..geometry.polyline import cumulative_length_m, interpolate_at_fractions
from .road_network import RoadNetwork, Street

SEGMENT_M = 40.0
BIKE_W = 1.8
POCKET_M = 35.0


def offset_polyline(poly: np.ndarray, d: npt.ArrayLike) -> np.ndarray:
    """Shift a polyline by d metres to its left (d may vary per vertex)."""
    t = np.gradient(poly, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    return poly + n * np.asarray(d, dtype=np.float64).reshape(-1, 1)


def sub_polyline(poly: np.ndarray, s0: float, s1: float, n: int | None = None) -> np.ndarray:
    cum = cumulative_length_m(poly)
    total = cum[-1]
    n = n or max(2, int(math.ceil((s1 - s0) / 2.0)) + 1)
    return interpolate_at_fractions(poly, np.linspace(s0 / total, s1 / total, n))


@dataclass
class Seg:
    id: int
    center: np.ndarray  # [N, 2]
    width_m: float
    lane_type: str
    is_intersection: bool
    left_mark: str
    right_mark: str
    successors: list[int] = field(default_factory=list)
    left_offsets: np.ndarray | None = None  # optional per-vertex half widths (tapers)

    def boundaries(self) -> tuple[np.ndarray, np.ndarray]:
        h = self.width_m / 2
        return offset_polyline(self.center, h), offset_polyline(self.center, -h)

    def to_json(self) -> dict:
        left, right = self.boundaries()
        pt = lambda a: [{"x": round(float(x), 3), "y": round(float(y), 3), "z": 0.0} for x, y in a]  # noqa: E731
        return {
            "id": self.id,
            "is_intersection": self.is_intersection,
            "lane_type": self.lane_type,
            "centerline": pt(self.center),
            "left_lane_boundary": pt(left),
            "right_lane_boundary": pt(right),
            "left_lane_mark_type": self.left_mark,
            "right_lane_mark_type": self.right_mark,
            "successors": list(self.successors),
            "predecessors": [],
            "left_neighbor_id": None,
            "right_neighbor_id": None,
        }


@dataclass
class _LaneRun:
    """One lane along a street section in its travel direction: its segments, where it arrives and departs."""

    segs: list[Seg]
    kind: str  # "vehicle", "bike", "pocket"
    order: int  # 0 = leftmost (innermost) in its direction
    to_node: int
    from_node: int
    heading_in: float  # travel heading at the end
    heading_out: float  # travel heading at the start


class _Builder:
    def __init__(self, net: RoadNetwork) -> None:
        self.net = net
        self.next_id = 1_000_000
        self.segs: dict[int, Seg] = {}
        self.runs: list[_LaneRun] = []
        self.areas: list[Polygon] = []
        self.crossings: list[tuple[np.ndarray, np.ndarray]] = []
        self.radius = {n: self._node_radius(n) for n in net.nodes}

    def _id(self) -> int:
        self.next_id += 1
        return self.next_id

    def _width(self, s: Street) -> float:
        return 3.5 if s.major else 3.2

    def _half_width(self, s: Street) -> float:
        w = self._width(s)
        median = 3.2 if (s.pocket_at_a or s.pocket_at_b) else 0.0
        side = max(s.lanes_fwd, s.lanes_bwd) * w + (BIKE_W if s.bike else 0.0)
        return median / 2 + side if not s.oneway else s.lanes_fwd * w / 2 + (BIKE_W if s.bike else 0.0)

    def _node_radius(self, n: int) -> float:
        streets = self.net.streets_at(n)
        if len(streets) <= 1:
            return 0.0
        return 4.0 + max(self._half_width(s) for s in streets)

    def _new_segments(
        self, center: np.ndarray, width: float, lane_type: str, left: str, right: str, cuts: list[float] | None = None
    ) -> list[Seg]:
        cum = cumulative_length_m(center)
        total = cum[-1]
        bounds = sorted(set([0.0, total] + [c for c in (cuts or []) if 1.0 < c < total - 1.0]))
        pieces = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            k = max(1, int(math.ceil((b - a) / SEGMENT_M)))
            pieces.extend(np.linspace(a, b, k + 1)[:-1].tolist())
        pieces.append(total)
        segs: list[Seg] = []
        for a, b in zip(pieces[:-1], pieces[1:]):
            seg = Seg(self._id(), sub_polyline(center, a, b), width, lane_type, False, left, right)
            if segs:
                segs[-1].successors.append(seg.id)
            segs.append(seg)
            self.segs[seg.id] = seg
        return segs

    def build_street(self, s: Street) -> None:
        ra, rb = self.radius[s.a], self.radius[s.b]
        total = cumulative_length_m(s.polyline)[-1]
        if total - ra - rb < 15.0:
            return
        dense = sub_polyline(s.polyline, ra, total - rb, max(2, int((total - ra - rb) / 2)))
        length = cumulative_length_m(dense)[-1]
        w = self._width(s)
        median = 3.2 if (s.pocket_at_a or s.pocket_at_b) else 0.0
        two_way_center = "DOUBLE_SOLID_YELLOW" if (s.major or median) else "DASHED_YELLOW"
        for direction in ("fwd", "bwd") if not s.oneway else ("fwd",):
            n = s.lanes_fwd if direction == "fwd" else s.lanes_bwd
            base = dense if direction == "fwd" else dense[::-1]
            to_node, from_node = (s.b, s.a) if direction == "fwd" else (s.a, s.b)
            pocket = (s.pocket_at_b if direction == "fwd" else s.pocket_at_a) and length > POCKET_M + 20
            for k in range(n):  # k = 0 innermost / leftmost
                if s.oneway:
                    off = ((n - 1) / 2 - k) * w
                    left = "SOLID_YELLOW" if k == 0 else "DASHED_WHITE"
                else:
                    off = -(median / 2 + (k + 0.5) * w)
                    left = two_way_center if k == 0 else "DASHED_WHITE"
                    if k == 0 and pocket:
                        left = "SOLID_WHITE"
                right = "SOLID_WHITE" if (k == n - 1 and not s.bike) else "DASHED_WHITE" if k < n - 1 else "SOLID_WHITE"
                center = offset_polyline(base, off)
                cuts = [length - POCKET_M] if (pocket and k == 0) else None
                segs = self._new_segments(center, w, "VEHICLE", left, right, cuts)
                self.runs.append(
                    _LaneRun(segs, "vehicle", k, to_node, from_node, _heading(center, True), _heading(center, False))
                )
                if pocket and k == 0:
                    self._pocket(base, off, length, w, segs, to_node, from_node)
            if s.bike:  # the outermost lane on the right of its direction
                off = -(n * w / 2 + BIKE_W / 2) if s.oneway else -(median / 2 + n * w + BIKE_W / 2)
                center = offset_polyline(base, off)
                segs = self._new_segments(center, BIKE_W, "BIKE", "SOLID_WHITE", "NONE")
                self.runs.append(
                    _LaneRun(segs, "bike", 99, to_node, from_node, _heading(center, True), _heading(center, False))
                )
        half = self._half_width(s)
        left_edge = offset_polyline(dense, half)
        right_edge = offset_polyline(dense, -half)
        self.areas.append(Polygon(np.concatenate([left_edge, right_edge[::-1]])).buffer(0))
        for node, at_start in ((s.a, True), (s.b, False)):
            if len(self.net.streets_at(node)) >= 3:
                s_edge = 1.0 if at_start else length - 1.0
                s_edge2 = 4.0 if at_start else length - 4.0
                p1, p2 = interpolate_at_fractions(dense, np.array([s_edge, s_edge2]) / length)
                t = _unit(p2 - p1)
                nrm = np.array([-t[1], t[0]])
                self.crossings.append(
                    (np.stack([p1 - nrm * half, p1 + nrm * half]), np.stack([p2 - nrm * half, p2 + nrm * half]))
                )

    def _pocket(
        self,
        base: np.ndarray,
        inner_off: float,
        length: float,
        w: float,
        inner_segs: list[Seg],
        to_node: int,
        from_node: int,
    ) -> None:
        s0 = length - POCKET_M
        part = sub_polyline(base, s0, length, 18)
        frac = np.clip(np.linspace(0, POCKET_M, 18) / 10.0, 0, 1)
        frac = frac * frac * (3 - 2 * frac)
        center = offset_polyline(part, inner_off + frac * (-inner_off))  # from the inner lane to the median
        before = min(inner_segs[:-1] or inner_segs, key=lambda sg: np.linalg.norm(sg.center[-1] - center[0]))
        center[0] = before.center[-1]  # the pocket branches off exactly where that segment ends
        segs = self._new_segments(center, w, "VEHICLE", "DOUBLE_SOLID_YELLOW", "SOLID_WHITE")
        before.successors.append(segs[0].id)
        self.runs.append(
            _LaneRun(segs, "pocket", -1, to_node, from_node, _heading(center, True), _heading(center, False))
        )

    def build_node(self, node: int) -> None:
        arriving = [r for r in self.runs if r.to_node == node]
        departing = [r for r in self.runs if r.from_node == node]
        if not arriving or not departing:
            return
        pts = []
        by_street_in: dict[int, list[_LaneRun]] = {}
        for r in arriving:
            by_street_in.setdefault(r.from_node, []).append(r)
        by_street_out: dict[int, list[_LaneRun]] = {}
        for r in departing:
            by_street_out.setdefault(r.to_node, []).append(r)
        for src, ins in by_street_in.items():
            veh_in = sorted([r for r in ins if r.kind != "bike"], key=lambda r: r.order)
            has_pocket = any(r.kind == "pocket" for r in veh_in)
            for dst, outs in by_street_out.items():
                if dst == src:
                    continue
                veh_out = sorted([r for r in outs if r.kind == "vehicle"], key=lambda r: r.order)
                if not veh_in or not veh_out:
                    continue
                turn = _wrap(veh_out[0].heading_out - veh_in[-1].heading_in)
                if abs(turn) > math.radians(150):
                    continue
                pairs = []
                through = [r for r in veh_in if r.kind == "vehicle"]
                if abs(turn) < math.radians(35):
                    for i, r in enumerate(through):
                        pairs.append((r, veh_out[min(i, len(veh_out) - 1)]))
                    for b_in in [r for r in ins if r.kind == "bike"]:
                        for b_out in [r for r in outs if r.kind == "bike"]:
                            pairs.append((b_in, b_out))
                elif turn > 0:  # left
                    pairs.append(
                        (next(r for r in veh_in if r.kind == "pocket") if has_pocket else through[0], veh_out[0])
                    )
                else:  # right
                    pairs.append((through[-1], veh_out[-1]))
                for r_in, r_out in pairs:
                    c = _bezier(r_in.segs[-1].center[-1], r_in.heading_in, r_out.segs[0].center[0], r_out.heading_out)
                    seg = Seg(
                        self._id(),
                        c,
                        r_in.segs[-1].width_m,
                        r_in.segs[-1].lane_type,
                        True,
                        "NONE",
                        "NONE",
                        [r_out.segs[0].id],
                    )
                    self.segs[seg.id] = seg
                    r_in.segs[-1].successors.append(seg.id)
                    left, right = seg.boundaries()
                    pts.extend(left.tolist() + right.tolist())
        if len(pts) >= 3:
            self.areas.append(MultiPoint(pts).convex_hull.buffer(0.5))


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else v


def _heading(center: np.ndarray, at_end: bool) -> float:
    d = center[-1] - center[-2] if at_end else center[1] - center[0]
    return math.atan2(d[1], d[0])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _bezier(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float, n: int = 14) -> np.ndarray:
    d = float(np.linalg.norm(p1 - p0)) * 0.4
    c0 = p0 + d * np.array([math.cos(h0), math.sin(h0)])
    c1 = p1 - d * np.array([math.cos(h1), math.sin(h1)])
    s = np.linspace(0, 1, n)[:, None]
    return (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * c0 + 3 * (1 - s) * s**2 * c1 + s**3 * p1


def build_world_map(net: RoadNetwork) -> dict:
    """The whole world as an AV2 ``log_map_archive`` dict (city frame SIM, z = 0)."""
    b = _Builder(net)
    for s in net.streets:
        b.build_street(s)
    for n in net.nodes:
        b.build_node(n)
    pt = lambda a: [{"x": round(float(x), 3), "y": round(float(y), 3), "z": 0.0} for x, y in a]  # noqa: E731
    areas: dict[str, dict[str, Any]] = {}
    for k, poly in enumerate(p for p in b.areas if not p.is_empty):
        for g in getattr(poly, "geoms", [poly]):
            areas[str(len(areas) + 1)] = {"id": len(areas) + 1, "area_boundary": pt(np.asarray(g.exterior.coords)[:-1])}
    crossings = {str(k + 1): {"id": k + 1, "edge1": pt(e1), "edge2": pt(e2)} for k, (e1, e2) in enumerate(b.crossings)}
    lanes = {str(k): sg.to_json() for k, sg in b.segs.items()}
    return {"lane_segments": lanes, "drivable_areas": areas, "pedestrian_crossings": crossings}
