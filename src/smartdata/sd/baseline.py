"""The SD-only heuristic baseline: lane centerlines guessed from OSM road polylines alone.

Per frame (ego frame, metres):
1. Junctions: where SD polylines cross or where one ends on another (within ``touch_m``), clustered.
2. Each road polyline is cut ``junction_radius_m`` around every junction; the remaining road pieces get
   lanes by offsetting: one-way roads spread their lanes around the polyline; two-way roads put the
   forward lanes on the right (right-hand traffic) and the reversed backward lanes on the left. The lane
   count is the OSM ``lanes`` tag (split ⌈n/2⌉ forward, ⌊n/2⌋ backward on two-way roads) or, when
   missing, a default per road class; lane width 3.5 m (3.2 m on residential and service roads).
3. Inside a junction, each lane arriving there is connected to the nearest departing lane of every
   other road piece there by a cubic Bézier connector; topology arriving → connector → departing.
4. Confidence: 0.55, +0.15 when the lane count is tagged, +0.1 on major roads, lowered with distance
   from the ego (× (1 − 0.3·d/56 m)); connectors 0.35. Topology scores are 1 for constructed links.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np
from shapely.geometry import LineString, MultiPoint, Point
from shapely.ops import substring

from ..geometry.polyline import resample_by_arc_length

DEFAULT_LANES_PER_DIRECTION = {
    "motorway": 2,
    "trunk": 2,
    "primary": 2,
    "secondary": 1,
    "tertiary": 1,
    "residential": 1,
    "unclassified": 1,
    "service": 1,
    "living_street": 1,
}
MAJOR = {"motorway", "motorway_link", "trunk", "trunk_link", "primary", "primary_link", "secondary", "secondary_link"}


@dataclass(frozen=True)
class SDBaselineConfig:
    junction_radius_m: float = 9.0
    touch_m: float = 2.0
    lane_width_m: float = 3.5
    narrow_lane_width_m: float = 3.2
    min_piece_m: float = 4.0
    num_points: int = 11


@dataclass(frozen=True)
class SDBaselineLanes:
    """The baseline's lanes of one frame (ego frame, metres), highest index = last built."""

    points: np.ndarray  # [N, P, 3] float64, rounded to mm (z = 0)
    confidence: np.ndarray  # [N] float64, all different (ties broken by -1e-6 per index)
    topology: np.ndarray  # [N, N] int8: 1 where lane i's end is lane j's start

    def __len__(self) -> int:
        return len(self.points)

    def to_json(self) -> dict:
        """The evaluator's JSON form of the frame."""
        return {
            "lane_centerline": [
                {"id": i, "points": p.tolist(), "confidence": float(c)}
                for i, (p, c) in enumerate(zip(self.points, self.confidence))
            ],
            "topology_lclc": self.topology.astype(int).tolist(),
        }


@dataclass
class _Lane:
    points: np.ndarray  # [K, 2]
    confidence: float
    start_junction: int | None
    end_junction: int | None
    piece: int


def _lane_counts(highway: str, lanes: int, oneway: bool) -> tuple[int, int]:
    base = highway.replace("_link", "")
    if lanes and lanes > 0:
        if oneway:
            return lanes, 0
        return max(1, (lanes + 1) // 2), max(1, lanes // 2)
    per_dir = DEFAULT_LANES_PER_DIRECTION.get(base, 1)
    return (per_dir, 0) if oneway else (per_dir, per_dir)


def _offset(line: np.ndarray, d: float) -> np.ndarray | None:
    """Polyline shifted by d metres to the left (negative: right), same direction."""
    if abs(d) < 1e-9:
        return line
    g = LineString(line).offset_curve(d, join_style="round")
    if g.is_empty or g.geom_type != "LineString" or g.length < 1.0:
        return None
    pts = np.asarray(g.coords)
    # shapely keeps the direction for offset_curve; guard against flips on degenerate input
    if np.dot(pts[-1] - pts[0], line[-1] - line[0]) < 0:
        pts = pts[::-1]
    return pts


def _junctions(lines: list[LineString], touch_m: float) -> list[Point]:
    pts: list[Point] = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a, b = lines[i], lines[j]
            if a.distance(b) > touch_m:
                continue
            inter = a.intersection(b)
            if not inter.is_empty and inter.geom_type in ("Point", "MultiPoint"):
                pts.extend(getattr(inter, "geoms", [inter]))
            else:  # touching without crossing: an end of one near the other
                for line, other in ((a, b), (b, a)):
                    for end in (Point(line.coords[0]), Point(line.coords[-1])):
                        if end.distance(other) <= touch_m:
                            pts.append(other.interpolate(other.project(end)))
    clusters: list[list[Point]] = []
    for p in pts:
        for c in clusters:
            if c[0].distance(p) < 5.0:
                c.append(p)
                break
        else:
            clusters.append([p])
    return [MultiPoint(c).centroid for c in clusters]


def _bezier(p0: np.ndarray, t0: np.ndarray, p1: np.ndarray, t1: np.ndarray, n: int = 11) -> np.ndarray:
    d = float(np.linalg.norm(p1 - p0)) / 3.0
    c0, c1 = p0 + t0 * d, p1 - t1 * d
    s = np.linspace(0, 1, n)[:, None]
    return (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * c0 + 3 * (1 - s) * s**2 * c1 + s**3 * p1


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else v


def sd_baseline_lanes(
    sd_points: list, sd_highway: list, sd_lanes: list, sd_oneway: list, cfg: SDBaselineConfig | None = None
) -> SDBaselineLanes:
    """The baseline's lanes and links for one frame (the shard row's SD columns)."""
    cfg = cfg or SDBaselineConfig()
    lines = [LineString(np.asarray(p, dtype=np.float64)) for p in sd_points if len(p) >= 2]
    attrs = [(h, l, o) for p, h, l, o in zip(sd_points, sd_highway, sd_lanes, sd_oneway) if len(p) >= 2]
    junctions = _junctions(lines, cfg.touch_m)
    lanes: list[_Lane] = []
    piece_id = 0
    for line, (hw, n_lanes, oneway) in zip(lines, attrs):
        cuts = sorted((line.project(j), k) for k, j in enumerate(junctions) if line.distance(j) < cfg.touch_m + 1.0)
        # pieces between junction zones, remembering which junction bounds each end
        bounds: list[tuple[float, int | None]] = [(0.0, None)]
        for s, k in cuts:
            bounds.append((s - cfg.junction_radius_m, k))
            bounds.append((s + cfg.junction_radius_m, k))
        bounds.append((line.length, None))
        nf, nb = _lane_counts(hw, n_lanes, oneway)
        width = (
            cfg.narrow_lane_width_m
            if hw.replace("_link", "") in ("residential", "service", "living_street", "unclassified")
            else cfg.lane_width_m
        )
        base_conf = 0.55 + (0.15 if n_lanes and n_lanes > 0 else 0.0) + (0.1 if hw in MAJOR else 0.0)
        for (a, ja), (b, jb) in zip(bounds[0::2], bounds[1::2]):
            a, b = max(a, 0.0), min(b, line.length)
            if b - a < cfg.min_piece_m:
                continue
            piece = np.asarray(substring(line, a, b).coords)
            if len(piece) < 2:
                continue
            offsets = (
                [((k - (nf - 1) / 2) * width, False) for k in range(nf)]
                if oneway
                else [(-(k + 0.5) * width, False) for k in range(nf)] + [((k + 0.5) * width, True) for k in range(nb)]
            )
            for off, reverse in offsets:
                pts = _offset(piece, off)
                if pts is None:
                    continue
                start_j, end_j = ja, jb
                if reverse:
                    pts, start_j, end_j = pts[::-1], jb, ja
                dist = float(np.min(np.hypot(pts[:, 0], pts[:, 1])))
                lanes.append(_Lane(pts, base_conf * (1 - 0.3 * min(dist, 56.0) / 56.0), start_j, end_j, piece_id))
            piece_id += 1
    edges: list[tuple[int, int]] = []
    connectors: list[_Lane] = []
    for j in range(len(junctions)):
        arriving = [i for i, l in enumerate(lanes) if l.end_junction == j]
        leaving = [i for i, l in enumerate(lanes) if l.start_junction == j]
        for i in arriving:
            li = lanes[i]
            by_piece: dict[int, int] = {}
            for k in leaving:
                if lanes[k].piece == li.piece:
                    continue
                d = np.linalg.norm(lanes[k].points[0] - li.points[-1])
                if lanes[k].piece not in by_piece or d < np.linalg.norm(
                    lanes[by_piece[lanes[k].piece]].points[0] - li.points[-1]
                ):
                    by_piece[lanes[k].piece] = k
            for k in by_piece.values():
                lk = lanes[k]
                t0 = _unit(li.points[-1] - li.points[-2])
                t1 = _unit(lk.points[1] - lk.points[0])
                if np.dot(t0, t1) < -0.5:  # no U-turns
                    continue
                c = _bezier(li.points[-1], t0, lk.points[0], t1)
                cid = len(lanes) + len(connectors)
                connectors.append(_Lane(c, 0.35, j, j, -1))
                edges.extend([(i, cid), (cid, k)])
    all_lanes = lanes + connectors
    n = len(all_lanes)
    topo = np.zeros((n, n), dtype=np.float32)
    for a, b in edges:
        topo[a, b] = 1.0
    pts = np.zeros((n, cfg.num_points, 3))
    for i, lane in enumerate(all_lanes):
        xyz = np.concatenate([lane.points, np.zeros((len(lane.points), 1))], axis=1)
        pts[i] = np.round(resample_by_arc_length(xyz, cfg.num_points), 3)
    conf = np.array([round(float(lane.confidence) - 1e-6 * i, 6) for i, lane in enumerate(all_lanes)], np.float64)
    return SDBaselineLanes(pts, conf, topo.astype(np.int8))


def sd_baseline_frame(
    sd_points: list, sd_highway: list, sd_lanes: list, sd_oneway: list, cfg: SDBaselineConfig | None = None
) -> dict:
    """The baseline's predictions for one frame in the evaluator's JSON form."""
    return sd_baseline_lanes(sd_points, sd_highway, sd_lanes, sd_oneway, cfg).to_json()


def sd_baseline_dataset(rows: Iterable[dict]) -> Iterator[tuple[str, dict]]:
    """(frame id, the frame's predictions in JSON form) for every row, streamed."""
    for r in rows:
        yield r["frame_id"], sd_baseline_frame(r["sd_points"], r["sd_highway"], r["sd_lanes"], r["sd_oneway"])
