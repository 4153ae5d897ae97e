"""What the aerial renderer draws, built once from an HD map in city coordinates (metres).

Layers: asphalt (drivable areas ∪ lane polygons), sidewalks and curbs (a band around the asphalt),
lane markings from the boundary mark types (solid, dashed, double; white and yellow), crosswalk stripes,
buildings with heights, trees (some over the lanes), parked and moving cars. Placement is random but
deterministic for a seed, and nothing solid is put on the road except cars and overhanging canopy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import shapely
import shapely.prepared
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import substring, unary_union

from ..av2.hd_map import HDMap
from ..av2.lane_segment import LaneSegment

ZONE_M = 70.0  # imagery is rendered this far around the roads (a crop reaches 56 m from its ego)
MARK_WIDTH_M = 0.15
DOUBLE_GAP_M = 0.12
DASH_M, GAP_M = 3.0, 9.0  # US practice: 10 ft lines, 30 ft gaps


@dataclass
class Marking:
    polygon: Polygon
    color: str  # "white" or "yellow"


@dataclass
class Building:
    polygon: Polygon
    height_m: float
    color: tuple[int, int, int]


@dataclass
class Tree:
    x_m: float
    y_m: float
    radius_m: float


@dataclass
class Car:
    polygon: Polygon
    heading_rad: float
    color: tuple[int, int, int]


@dataclass
class Scene:
    asphalt: BaseGeometry
    sidewalk: BaseGeometry
    bike_paint: BaseGeometry
    markings: list[Marking] = field(default_factory=list)
    crosswalks: list[Polygon] = field(default_factory=list)
    buildings: list[Building] = field(default_factory=list)
    trees: list[Tree] = field(default_factory=list)
    cars: list[Car] = field(default_factory=list)
    bounds_m: tuple[float, float, float, float] = (0, 0, 0, 0)
    zone: BaseGeometry | None = None  # where anything is drawn: the roads and ZONE_M around them
    index: dict = field(default_factory=dict)  # layer → (STRtree, items), for per-block queries

    def build_index(self, cell_m: float = 150.0) -> None:
        """Cut the big area layers into cells and index every layer, so a render block touches only its part."""

        def cells(geom: BaseGeometry | None) -> list[BaseGeometry]:
            if geom is None or geom.is_empty:
                return []
            x0, y0, x1, y1 = geom.bounds
            out = []
            for gx in np.arange(x0, x1 + cell_m, cell_m):
                for gy in np.arange(y0, y1 + cell_m, cell_m):
                    part = geom.intersection(box(gx, gy, gx + cell_m, gy + cell_m))
                    if not part.is_empty:
                        out.append(part)
            return out

        layers: dict[str, list[Any]] = {  # geometries, or items with a .polygon / a tree's position
            "asphalt": cells(self.asphalt),
            "sidewalk": cells(self.sidewalk),
            "bike": cells(self.bike_paint),
            "markings": self.markings,
            "crosswalks": self.crosswalks,
            "buildings": self.buildings,
            "trees": self.trees,
            "cars": self.cars,
        }
        for name, items in layers.items():
            geoms = [
                getattr(i, "polygon", None)
                or (shapely.Point(i.x_m, i.y_m).buffer(i.radius_m + 8) if isinstance(i, Tree) else i)
                for i in items
            ]
            self.index[name] = (shapely.STRtree(geoms) if geoms else None, items)

    def query(self, name: str, area: BaseGeometry) -> list:
        tree, items = self.index.get(name, (None, []))
        if tree is None:
            return []
        return [items[i] for i in sorted(tree.query(area, predicate="intersects"))]


def _mark_parts(mark_type: str) -> list[tuple[str, bool, float]]:
    """(color, dashed, lateral offset) per painted line of an AV2 mark type."""
    t = mark_type.upper()
    if t in ("NONE", "UNKNOWN", ""):
        return []
    color = "yellow" if "YELLOW" in t else "white"
    if t.startswith("DOUBLE_SOLID"):
        return [(color, False, -DOUBLE_GAP_M), (color, False, DOUBLE_GAP_M)]
    if t.startswith("DOUBLE_DASH"):
        return [(color, True, -DOUBLE_GAP_M), (color, True, DOUBLE_GAP_M)]
    if t.startswith("SOLID_DASH"):
        return [(color, False, -DOUBLE_GAP_M), (color, True, DOUBLE_GAP_M)]
    if t.startswith("DASH_SOLID"):
        return [(color, True, -DOUBLE_GAP_M), (color, False, DOUBLE_GAP_M)]
    if t.startswith("DASHED"):
        return [(color, True, 0.0)]
    return [(color, False, 0.0)]


def _dashes(line: LineString, phase_m: float) -> list[LineString]:
    out, s = [], -phase_m
    while s < line.length:
        a, b = max(s, 0.0), min(s + DASH_M, line.length)
        if b - a > 0.2:
            out.append(cast(LineString, substring(line, a, b)))  # b − a > 0.2: a line, never a point
        s += DASH_M + GAP_M
    return out


def build_markings(hd_map: HDMap) -> list[Marking]:
    seen: set[tuple] = set()
    out: list[Marking] = []
    for ls in hd_map.lane_segments.values():
        for pts, mark in ((ls.left_boundary, ls.left_mark_type), (ls.right_boundary, ls.right_mark_type)):
            key = tuple(np.round(pts[:, :2], 1).ravel()), mark
            rkey = tuple(np.round(pts[::-1, :2], 1).ravel()), mark
            if key in seen or rkey in seen:
                continue
            seen.add(key)
            line = LineString(pts[:, :2])
            if line.length < 0.3:
                continue
            for color, dashed, offset in _mark_parts(mark):
                base = line.offset_curve(offset) if offset else line
                if base.is_empty or base.geom_type != "LineString":
                    continue
                pieces = _dashes(base, phase_m=(ls.id % 7) * 1.3) if dashed else [base]
                for p in pieces:
                    out.append(Marking(p.buffer(MARK_WIDTH_M / 2, cap_style="flat"), color))
    return out


def lane_polygon(ls: LaneSegment) -> Polygon:
    ring = np.concatenate([ls.left_boundary[:, :2], ls.right_boundary[::-1, :2]])
    poly = Polygon(ring)
    return poly if poly.is_valid else poly.buffer(0)


def build_scene(hd_map: HDMap, seed: int, density: float = 1.0) -> Scene:
    rng = np.random.default_rng(seed)
    lanes = [lane_polygon(ls) for ls in hd_map.lane_segments.values()]
    areas = [Polygon(a.boundary[:, :2]).buffer(0) for a in hd_map.drivable_areas.values() if len(a.boundary) >= 3]
    asphalt = unary_union(lanes + areas).buffer(0.05)
    bike = unary_union(
        [lane_polygon(ls) for ls in hd_map.lane_segments.values() if ls.lane_type == "BIKE" and ls.id % 3 == 0]
        or [Polygon()]
    )
    sidewalk = asphalt.buffer(3.0, join_style="mitre", mitre_limit=3).difference(asphalt)
    x0, y0, x1, y1 = asphalt.bounds if not asphalt.is_empty else (0, 0, 1, 1)
    x0, y0, x1, y1 = x0 - 40, y0 - 40, x1 + 40, y1 + 40
    scene = Scene(asphalt, sidewalk, bike, build_markings(hd_map), bounds_m=(x0, y0, x1, y1))
    for pc in hd_map.pedestrian_crossings.values():
        scene.crosswalks.extend(_crosswalk_stripes(pc.edge1[:, :2], pc.edge2[:, :2]))
    keepout = shapely.prepared.prep(asphalt.buffer(5.0))
    near_road = shapely.prepared.prep(asphalt.buffer(1.0))
    scene.zone = zone = asphalt.buffer(ZONE_M).simplify(2.0)
    tree_zone = asphalt.buffer(4.5).difference(asphalt.buffer(2.0))
    segments = list(hd_map.lane_segments.values())
    # buildings: rejection sampling in the free space near the roads, aligned with the nearest lane
    placed: list[Polygon] = []
    placed_grid: dict[tuple[int, int], list[Polygon]] = {}  # 50 m buckets: only nearby buildings are compared
    lane_tree = shapely.STRtree(lanes) if lanes else None
    for cx, cy in _points_in(zone, rng, per_m2=density / 600):
        w, l = rng.uniform(8, 26), rng.uniform(8, 30)
        ang = _nearest_lane_angle(segments, lane_tree, cx, cy, rng)
        poly = shapely.affinity.rotate(box(cx - l / 2, cy - w / 2, cx + l / 2, cy + w / 2), ang, use_radians=True)
        cell = (int(cx // 50), int(cy // 50))
        nearby = [
            p for dx in (-1, 0, 1) for dy in (-1, 0, 1) for p in placed_grid.get((cell[0] + dx, cell[1] + dy), [])
        ]
        if keepout.intersects(poly) or any(poly.buffer(2.0).intersects(p) for p in nearby):
            continue
        placed.append(poly)
        placed_grid.setdefault(cell, []).append(poly)
        tone = rng.choice(
            [[150, 150, 150], [170, 160, 150], [140, 100, 90], [190, 190, 185], [110, 110, 120], [160, 130, 100]]
        )
        height_m = float(rng.uniform(4, 25))  # drawn before the colour, as always (the seeded worlds depend on it)
        rgb = tone + rng.integers(-12, 12, 3)
        scene.buildings.append(Building(poly, height_m, (int(rgb[0]), int(rgb[1]), int(rgb[2]))))
    occupied = shapely.STRtree(placed) if placed else None

    def free(pt: shapely.Point, r: float) -> bool:
        return occupied is None or not len(occupied.query(pt.buffer(r), predicate="intersects"))

    for cx, cy in _points_in(zone, rng, per_m2=density / 250):
        r = float(rng.uniform(1.8, 5.0))
        pt = shapely.Point(cx, cy)
        if near_road.contains(pt) or not free(pt, r * 0.6):
            continue
        scene.trees.append(Tree(cx, cy, r))
    # canopy over some lanes: trees rooted in the verge whose crown reaches the road
    if not tree_zone.is_empty:
        for cx, cy in _points_in(tree_zone, rng, per_m2=density / 120):
            if free(shapely.Point(cx, cy), 0.01):
                scene.trees.append(Tree(cx, cy, float(rng.uniform(3.5, 6.0))))
    scene.cars = _cars(hd_map, rng, density)
    scene.build_index()
    return scene


def _points_in(zone: BaseGeometry, rng: np.random.Generator, per_m2: float) -> list[tuple[float, float]]:
    """Uniform random points inside a (multi)polygon, about ``per_m2`` per square metre."""
    out = []
    for g in getattr(zone, "geoms", [zone]):
        if g.is_empty:
            continue
        x0, y0, x1, y1 = g.bounds
        n = rng.poisson(g.area * per_m2)
        prepared = shapely.prepared.prep(g)
        tries = 0
        while n > 0 and tries < 20 * (n + 10):
            tries += 1
            p = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
            if prepared.contains(shapely.Point(p)):
                out.append(p)
                n -= 1
    return out


def _nearest_lane_angle(
    segments: list[LaneSegment], tree: shapely.STRtree | None, cx: float, cy: float, rng: np.random.Generator
) -> float:
    if tree is None:
        return float(rng.uniform(0, math.pi))
    ls = segments[int(tree.nearest(shapely.Point(cx, cy)))]
    d = ls.right_boundary[-1, :2] - ls.right_boundary[0, :2]
    return float(math.atan2(d[1], d[0]))


def _crosswalk_stripes(e1: np.ndarray, e2: np.ndarray) -> list[Polygon]:
    """Continental crosswalk: bars joining the two edges, 0.6 m wide every 1.2 m."""
    a, b = LineString(e1), LineString(e2)
    n = max(1, int(min(a.length, b.length) / 1.2))
    out = []
    for k in range(n):
        s0, s1 = (k + 0.25) / n, (k + 0.75) / n
        p = [
            a.interpolate(s0, normalized=True),
            a.interpolate(s1, normalized=True),
            b.interpolate(s1, normalized=True),
            b.interpolate(s0, normalized=True),
        ]
        poly = Polygon([(q.x, q.y) for q in p])
        if poly.is_valid and poly.area > 0.05:
            out.append(poly)
    return out


CAR_COLORS = [
    (235, 235, 235),
    (30, 30, 35),
    (150, 150, 155),
    (120, 20, 25),
    (25, 45, 110),
    (200, 200, 190),
    (60, 60, 70),
    (170, 140, 80),
]


def _cars(hd_map: HDMap, rng: np.random.Generator, density: float) -> list[Car]:
    cars = []
    for ls in hd_map.lane_segments.values():
        if ls.lane_type != "VEHICLE":
            continue
        c = ls.centerline()[:, :2]
        line = LineString(c)
        if line.length < 6:
            continue
        parked = (
            not ls.is_intersection
            and ls.right_neighbor_id is None
            and ls.right_mark_type.startswith("SOLID")
            and rng.random() < 0.35 * density
        )
        n = int(line.length // 7) if parked else int(rng.random() < 0.25 * density)
        right = LineString(ls.right_boundary[:, :2])
        for k in range(n):
            if parked and rng.random() < 0.35:
                continue
            s = (k + 0.5) * 7 if parked else rng.uniform(2, line.length - 2)
            p = (right if parked else line).interpolate(min(s, (right if parked else line).length))
            q = line.interpolate(min(s + 0.5, line.length))
            p0 = line.interpolate(max(s - 0.5, 0))
            heading = math.atan2(q.y - p0.y, q.x - p0.x)
            cx, cy = p.x, p.y
            if parked:  # 1.1 m to the left of the right boundary, i.e. inside the lane
                cx -= 1.1 * math.sin(heading)
                cy += 1.1 * math.cos(heading)
            body = shapely.affinity.rotate(
                box(cx - 2.3, cy - 0.92, cx + 2.3, cy + 0.92), heading, origin=(cx, cy), use_radians=True
            )
            cars.append(Car(body, heading, CAR_COLORS[int(rng.integers(len(CAR_COLORS)))]))
    return cars
