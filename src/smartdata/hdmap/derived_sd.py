"""A degraded SD road list made from an HD map itself, for offline tests (labelled simulated).

Like ``smart sim city`` turns its HD map into OSM (see :mod:`smartdata.sim.world`), with the same degradation:

1. Roads: the non-intersection vehicle-lane chains (``build_chains``), longest first; a chain whose points lie
   mostly (≥ half) within ``beside_m`` of an accepted road's chain and parallel or antiparallel to it (within
   25°) is one more lane of that road (same or opposite direction). The road's axis is its first chain shifted
   sideways to the middle of all its lanes.
2. Degradation: the axis's interior is shifted sideways by 1–4 m (a sine window, the ends stay), simplified
   (Douglas–Peucker, 1.5 m) and its nodes jittered by 0.3 m; 20 % of roads lose their ``lanes`` tag and 10 %
   carry a wrong count (±1); one-way roads carry ``oneway=yes``; ``highway`` is primary (≥ 6 lanes), secondary
   (≥ 3) or residential.
3. WGS84 through the map's georeference. Deterministic for a seed and a map.
4. Declared extent: the box of the map's vehicle lanes grown by ``extent_margin_m`` (a crop's reach): the
   derived roads are complete wherever the HD map is, so a frame at the map's edge is covered (its crop sees
   no roads beyond the map, as its ground truth sees no lanes there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import LineString

from ..av2.lane_graph import LaneGraphConfig, build_chains
from ..geometry.polyline import length_m, resample_by_arc_length
from ..geometry.region import DEFAULT_REGION
from ..sd.road import RoadRecord, RoadSet
from ..sim import SIMULATED_LABEL
from ..sim.world_map import offset_polyline
from .lane_map import VEHICLE_TYPES, LaneMap

PARALLEL_COS = math.cos(math.radians(25.0))


@dataclass(frozen=True)
class DerivedSDConfig:
    seed: int = 0
    beside_m: float = 8.0  # lanes of one road lie this close to each other
    min_road_m: float = 10.0  # shorter chains make no road
    shift_m: tuple[float, float] = (1.0, 4.0)
    simplify_m: float = 1.5
    jitter_m: float = 0.3
    drop_lanes_tag: float = 0.2
    wrong_lanes_tag: float = 0.1
    extent_margin_m: float = DEFAULT_REGION.footprint_radius_m + 10.0


@dataclass(frozen=True)
class _Line:
    xy: np.ndarray  # [N, 2], about 1 m apart
    tangent: np.ndarray  # [N, 2] unit


def _dense(line: np.ndarray) -> _Line:
    xy = resample_by_arc_length(line[:, :2], max(2, int(math.ceil(length_m(line[:, :2]))) + 1))
    t = np.gradient(xy, axis=0)
    return _Line(xy, t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9))


def _roads(lines: list[_Line], beside_m: float) -> list[tuple[int, list[int]]]:
    """(first chain, [other chains of that road]) in order of decreasing length."""
    owner = np.concatenate([np.full(len(ln.xy), i) for i, ln in enumerate(lines)])
    pts = np.concatenate([ln.xy for ln in lines])
    tan = np.concatenate([ln.tangent for ln in lines])
    tree = cKDTree(pts)
    order = sorted(range(len(lines)), key=lambda i: (-len(lines[i].xy), i))
    start = np.concatenate([[0], np.cumsum([len(ln.xy) for ln in lines])])
    beside: dict[int, set[int]] = {i: set() for i in range(len(lines))}  # i's points mostly near j
    for i in range(len(lines)):
        sl = slice(start[i], start[i + 1])
        hits: dict[int, int] = {}
        for p_idx, nbrs in zip(range(sl.start, sl.stop), tree.query_ball_point(pts[sl], beside_m)):
            near = {int(owner[q]) for q in nbrs if owner[q] != i and abs(float(tan[q] @ tan[p_idx])) >= PARALLEL_COS}
            for j in near:
                hits[j] = hits.get(j, 0) + 1
        beside[i] = {j for j, n in hits.items() if n >= 0.5 * len(lines[i].xy)}
    taken: set[int] = set()
    out = []
    for i in order:
        if i in taken:
            continue
        members = [j for j in order if j not in taken and j != i and i in beside[j]]
        taken.update([i, *members])
        out.append((i, members))
    return out


def derived_sd_roads(lane_map: LaneMap, config: DerivedSDConfig | None = None) -> RoadSet:
    """SD road records (WGS84) degraded from the map's vehicle lanes, labelled simulated."""
    config = config or DerivedSDConfig()
    chains, _ = build_chains(lane_map.hd_map, LaneGraphConfig(lane_types=VEHICLE_TYPES))
    chains = [c for c in chains if not c.is_intersection and c.length_m >= config.min_road_m]
    lines = [_dense(c.centerline_city) for c in chains]
    rng = np.random.default_rng([config.seed, int(lane_map.sha8, 16)])
    records = []
    for way_id, (i, members) in enumerate(_roads(lines, config.beside_m) if lines else [], start=1):
        ref = lines[i]
        fwd, bwd, offsets = 1, 0, [0.0]
        for j in members:
            _, idx = cKDTree(ref.xy).query(lines[j].xy)
            d = lines[j].xy - ref.xy[idx]
            normal = np.stack([-ref.tangent[idx, 1], ref.tangent[idx, 0]], axis=1)
            offsets.append(float(np.median(np.sum(d * normal, axis=1))))
            same = float(np.median(np.sum(lines[j].tangent * ref.tangent[idx], axis=1))) > 0
            fwd, bwd = (fwd + 1, bwd) if same else (fwd, bwd + 1)
        axis = offset_polyline(ref.xy, 0.5 * (max(offsets) + min(offsets)))
        records.append(_degraded_record(way_id, axis, fwd, bwd, lane_map, config, rng))
    return RoadSet(
        records,
        [],
        f"{SIMULATED_LABEL}:derived-from-hdmap:{lane_map.format}:{lane_map.sha8}",
        _grown_box(lane_map.summary().bbox_lonlat, config.extent_margin_m),
    )


def _grown_box(box: tuple[float, float, float, float], margin_m: float) -> tuple[float, float, float, float]:
    w, s, e, n = box
    dlat = margin_m / 111_000.0
    dlon = margin_m / (111_000.0 * max(math.cos(math.radians(max(abs(s), abs(n)))), 0.05))
    return (w - dlon, s - dlat, e + dlon, n + dlat)


def _degraded_record(
    way_id: int,
    axis: np.ndarray,
    fwd: int,
    bwd: int,
    lane_map: LaneMap,
    config: DerivedSDConfig,
    rng: np.random.Generator,
) -> RoadRecord:
    shift = rng.uniform(*config.shift_m) * rng.choice([-1, 1])
    w = np.sin(np.linspace(0.0, np.pi, len(axis)))
    line = offset_polyline(axis, shift * w)
    simplified = np.asarray(LineString(line).simplify(config.simplify_m).coords)
    if len(simplified) < 2:
        simplified = line[[0, -1]]
    simplified = simplified + rng.normal(0.0, config.jitter_m, simplified.shape)
    lanes = fwd + bwd
    tags = {
        "highway": "primary" if lanes >= 6 else "secondary" if lanes >= 3 else "residential",
        "source": f"{SIMULATED_LABEL}: derived from HD map {lane_map.sha8}",
    }
    u = rng.random()
    if u >= config.drop_lanes_tag + config.wrong_lanes_tag:
        tags["lanes"] = str(lanes)
    elif u >= config.drop_lanes_tag:
        tags["lanes"] = str(max(1, lanes + int(rng.choice([-1, 1]))))
    if bwd == 0:
        tags["oneway"] = "yes"
    lat, lon = lane_map.georef.local_to_wgs84(simplified[:, 0], simplified[:, 1])
    return RoadRecord(way_id, np.stack([lon, lat], axis=1), tags)
