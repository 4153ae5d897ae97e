"""Ground-truth lane graphs per frame, after OpenLane-V2.

1. Keep lane segments of the chosen types (VEHICLE and BUS by default, BIKE by a switch).
2. Chain: segment a continues into b when a has exactly one successor b, b has exactly one predecessor a
   (both counted among kept segments) and, by default, both share lane type and intersection flag.
3. Transform each chain's centerline (z from the boundaries) into the ego frame.
4. Clip to the region (100 m × 50 m): a chain that leaves and re-enters becomes two lanes.
5. Topology: ``topology_lclc[i, j] = 1`` when lane i ends where its chain ends, lane j starts where its
   chain starts, and the last segment of i's chain links to the first segment of j's chain — that is, the
   end of i meets the start of j inside the region. A lane cut by the region boundary has no successor there.
6. Resample each lane to 11 points evenly by arc length (OpenLane-V2 evaluation form).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.polyline import clip_to_region_with_arcs, cumulative_length_m, resample_by_arc_length
from ..geometry.region import DEFAULT_REGION, EgoRegion
from ..geometry.se3 import SE3
from .hd_map import HDMap

ARC_TOL_M = 1e-6


@dataclass(frozen=True)
class LaneGraphConfig:
    lane_types: tuple[str, ...] = ("VEHICLE", "BUS")
    include_bike: bool = False
    chain_requires_same_type: bool = True
    chain_requires_same_intersection: bool = True
    num_points: int = 11
    region: EgoRegion = DEFAULT_REGION
    min_lane_length_m: float = 0.1  # pieces shorter than this after clipping are dropped

    @property
    def kept_types(self) -> tuple[str, ...]:
        return tuple(self.lane_types) + (("BIKE",) if self.include_bike and "BIKE" not in self.lane_types else ())


@dataclass(frozen=True)
class Lane:
    points: np.ndarray  # [num_points, 3] ego frame, resampled
    points_dense: np.ndarray  # [K, 3] ego frame, clipped, before resampling
    lane_type: str
    is_intersection: bool
    segment_ids: tuple[int, ...]


@dataclass(frozen=True)
class LaneGraph:
    frame_id: str
    lanes: list[Lane]
    topology_lclc: np.ndarray = field(repr=False)  # [N, N] uint8

    def __post_init__(self) -> None:
        n = len(self.lanes)
        if self.topology_lclc.shape != (n, n):
            raise ValueError(f"topology_lclc must be [{n}, {n}], got {self.topology_lclc.shape}")

    def to_json(self) -> dict:
        return {
            "frame_id": self.frame_id,
            "lane_centerline": [
                {
                    "id": i,
                    "points": np.round(lane.points, 4).tolist(),
                    "lane_type": lane.lane_type,
                    "is_intersection": lane.is_intersection,
                    "segment_ids": list(lane.segment_ids),
                }
                for i, lane in enumerate(self.lanes)
            ],
            "topology_lclc": self.topology_lclc.astype(int).tolist(),
        }

    def successors(self) -> list[list[int]]:
        return [np.nonzero(row)[0].astype(int).tolist() for row in self.topology_lclc]


@dataclass(frozen=True)
class _Chain:
    segment_ids: tuple[int, ...]
    centerline_city: np.ndarray  # [K, 3]
    segment_arcs: tuple[tuple[float, float], ...]  # arc range of each segment on the chain
    lane_type: str
    is_intersection: bool
    center_xy: np.ndarray  # [2] centre of the vertices' bounding box (city frame), for culling
    radius_m: float  # every vertex lies within this distance of center_xy
    length_m: float  # arc length (a rigid transform keeps it)
    resampled_city: np.ndarray  # [num_points, 3]: resampling commutes with the rigid transform to the ego


def build_chains(hd_map: HDMap, config: LaneGraphConfig) -> tuple[list[_Chain], dict[int, list[int]]]:
    """Chains of the kept segments, and the chain-level successor lists (chain index → chain indices)."""
    kept = {k: ls for k, ls in hd_map.lane_segments.items() if ls.lane_type in config.kept_types}
    succ = {k: [s for s in ls.successors if s in kept] for k, ls in kept.items()}
    pred = {k: [p for p in ls.predecessors if p in kept] for k, ls in kept.items()}

    def continues(a: int, b: int) -> bool:
        la, lb = kept[a], kept[b]
        if config.chain_requires_same_type and la.lane_type != lb.lane_type:
            return False
        if config.chain_requires_same_intersection and la.is_intersection != lb.is_intersection:
            return False
        return len(succ[a]) == 1 and succ[a][0] == b and len(pred[b]) == 1 and pred[b][0] == a and a != b

    next_of = {a: succ[a][0] for a in kept if len(succ[a]) == 1 and continues(a, succ[a][0])}
    has_prev = set(next_of.values())
    starts = [k for k in sorted(kept) if k not in has_prev]
    visited: set[int] = set()
    sequences: list[list[int]] = []
    for s in starts:
        seq = [s]
        visited.add(s)
        while seq[-1] in next_of and next_of[seq[-1]] not in visited:
            seq.append(next_of[seq[-1]])
            visited.add(seq[-1])
        sequences.append(seq)
    for k in sorted(kept):  # pure cycles: break at the smallest id
        if k in visited:
            continue
        seq = [k]
        visited.add(k)
        while seq[-1] in next_of and next_of[seq[-1]] not in visited:
            seq.append(next_of[seq[-1]])
            visited.add(seq[-1])
        sequences.append(seq)

    chains: list[_Chain] = []
    for seq in sequences:
        parts: list[np.ndarray] = []
        arcs: list[tuple[float, float]] = []
        offset = 0.0
        for i, sid in enumerate(seq):
            c = kept[sid].centerline()
            seg_len = float(cumulative_length_m(c)[-1])
            if i > 0 and np.linalg.norm(parts[-1][-1] - c[0]) < 1e-9:
                c = c[1:]
            elif i > 0:
                offset += float(np.linalg.norm(parts[-1][-1] - c[0]))
            parts.append(c)
            arcs.append((offset, offset + seg_len))
            offset += seg_len
        first = kept[seq[0]]
        line = np.concatenate(parts)
        center = 0.5 * (line[:, :2].min(axis=0) + line[:, :2].max(axis=0))
        radius = float(np.max(np.hypot(*(line[:, :2] - center).T)))
        chains.append(
            _Chain(
                tuple(seq),
                line,
                tuple(arcs),
                first.lane_type,
                first.is_intersection,
                center,
                radius,
                float(cumulative_length_m(line)[-1]),
                resample_by_arc_length(line, config.num_points),
            )
        )
    head_of = {c.segment_ids[0]: i for i, c in enumerate(chains)}
    chain_succ = {
        i: sorted({head_of[s] for s in succ[c.segment_ids[-1]] if s in head_of}) for i, c in enumerate(chains)
    }
    return chains, chain_succ


def lane_graph_for_frame(
    hd_map: HDMap,
    city_SE3_ego: SE3,
    frame_id: str,
    config: LaneGraphConfig | None = None,
    _chains: tuple[list[_Chain], dict[int, list[int]]] | None = None,  # build_chains(hd_map, config), when known
) -> LaneGraph:
    """The OpenLane-V2-style lane graph of one frame (ego frame, clipped, 11 points per lane)."""
    config = config or LaneGraphConfig()
    chains, chain_succ = _chains if _chains is not None else build_chains(hd_map, config)
    ego_SE3_city = city_SE3_ego.inverse()
    ego_xy = city_SE3_ego.translation_m[:2]
    r = config.region
    reach_m = float(np.hypot(max(abs(r.x_min_m), abs(r.x_max_m)), max(abs(r.y_min_m), abs(r.y_max_m)))) + 1.0
    lanes: list[Lane] = []
    starts_chain: list[int | None] = []  # chain index if the lane begins at its chain's start
    ends_chain: list[int | None] = []
    for ci, chain in enumerate(chains):
        if np.hypot(*(chain.center_xy - ego_xy)) - chain.radius_m > reach_m:
            continue  # cannot reach the region
        pts = ego_SE3_city.transform_points(chain.centerline_city)
        x, y = pts[:, 0], pts[:, 1]
        if x.min() >= r.x_min_m and x.max() <= r.x_max_m and y.min() >= r.y_min_m and y.max() <= r.y_max_m:
            if chain.length_m < config.min_lane_length_m:
                continue
            # wholly inside: the lane is the chain; its resampling is the transformed city resampling
            lanes.append(
                Lane(
                    ego_SE3_city.transform_points(chain.resampled_city),
                    pts,
                    chain.lane_type,
                    chain.is_intersection,
                    chain.segment_ids,
                )
            )
            starts_chain.append(ci)
            ends_chain.append(ci)
            continue
        total = chain.length_m
        for piece, a, b in clip_to_region_with_arcs(pts, config.region):
            if b - a < config.min_lane_length_m:
                continue
            seg_ids = tuple(
                sid
                for sid, (s0, s1) in zip(chain.segment_ids, chain.segment_arcs)
                if min(s1, b) - max(s0, a) > ARC_TOL_M
            ) or (chain.segment_ids[0],)
            lanes.append(
                Lane(
                    points=resample_by_arc_length(piece, config.num_points),
                    points_dense=piece,
                    lane_type=chain.lane_type,
                    is_intersection=chain.is_intersection,
                    segment_ids=seg_ids,
                )
            )
            starts_chain.append(ci if a <= ARC_TOL_M else None)
            ends_chain.append(ci if b >= total - ARC_TOL_M else None)
    n = len(lanes)
    topo = np.zeros((n, n), dtype=np.uint8)
    lane_starting = {c: j for j, c in enumerate(starts_chain) if c is not None}
    for i, end_ci in enumerate(ends_chain):
        if end_ci is None:
            continue
        for cj in chain_succ.get(end_ci, []):
            j = lane_starting.get(cj)
            if j is not None and j != i:
                topo[i, j] = 1
    return LaneGraph(frame_id, lanes, topo)
