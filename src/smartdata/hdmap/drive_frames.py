"""Frames for maps without drive logs: ego poses synthesised along the lane centrelines.

The vehicle lanes are joined into chains (``build_chains``: a lane continues into its only successor), and each
chain of length L gets n = ⌈L / spacing_m⌉ poses at the middles of n equal pieces (at most ``spacing_m`` apart,
every point of the chain within spacing/2 of one), heading along the lane. A stretch of road is covered once per
direction of travel: a pose
is dropped when an already kept pose lies within ``0.75 · spacing_m`` with a heading within 45° (parallel lanes
of one carriageway), or, with ``both_directions = false``, within that distance whatever its heading (one pose per
stretch, one-way or not). Every lane point thus has a kept pose of its direction within 1.25 · spacing_m.
Chains are visited in id order, so the frames are the same in every run.

``max_frames`` > 0 keeps only the ``max_frames`` frames nearest the median position of all frames (ties by
frame id), a compact area for small datasets and tests; the kept frames keep their ids and order.

Frame ids: ``<map sha256[:8]>_<lane id>_<s_m>``: the lane segment holding the pose (the map's own id, characters
other than ``[A-Za-z0-9._-]`` replaced by ``-``) and the distance along it in whole metres.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields

import numpy as np

from ..av2.frames import Frame
from ..av2.lane_graph import LaneGraphConfig, build_chains
from ..errors import ConfigError
from ..geometry.polyline import cumulative_length_m
from .lane_map import VEHICLE_TYPES, LaneMap

DRIVE_KIND = "hdmap_drive"
HDMAP_CITY = "HDMAP"  # the frames' city code: an HD map is its own frame (see LaneMap.georef)
SAME_DIRECTION_RAD = math.radians(45.0)
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


@dataclass(frozen=True)
class DriveSamplingConfig:
    """``[sampling] drive = {spacing_m = 10, both_directions = true, max_frames = 0}`` (0: every frame)."""

    spacing_m: float = 10.0
    both_directions: bool = True
    max_frames: int = 0

    def __post_init__(self) -> None:
        ok = isinstance(self.spacing_m, (int, float)) and not isinstance(self.spacing_m, bool)
        if not (ok and math.isfinite(self.spacing_m) and self.spacing_m >= 1.0):
            raise ConfigError(f"[sampling] drive.spacing_m must be a number >= 1 (metres), got {self.spacing_m!r}")
        object.__setattr__(self, "spacing_m", float(self.spacing_m))  # 10 and 10.0 are the same pipeline
        if not isinstance(self.both_directions, bool):
            raise ConfigError(f"[sampling] drive.both_directions must be true or false, got {self.both_directions!r}")
        if not isinstance(self.max_frames, int) or isinstance(self.max_frames, bool) or self.max_frames < 0:
            raise ConfigError(
                f"[sampling] drive.max_frames must be an integer >= 0 (0 = every frame), got {self.max_frames!r}"
            )

    @classmethod
    def from_dict(cls, d: dict | None) -> "DriveSamplingConfig":
        d = dict(d or {})
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ConfigError(
                f"[sampling] drive: unknown key(s) {sorted(unknown)}; allowed: spacing_m, both_directions, max_frames"
            )
        return cls(**d)


def _stations(length_m: float, spacing_m: float) -> np.ndarray:
    """n = ⌈length / spacing⌉ stations at the middles of n equal pieces: every point is ≤ spacing/2 from one."""
    n = max(1, int(math.ceil(length_m / spacing_m - 1e-9)))
    return (np.arange(n) + 0.5) * (length_m / n)


def _pose_at(line: np.ndarray, cum: np.ndarray, s: float) -> tuple[np.ndarray, float]:
    p = np.array([np.interp(s, cum, line[:, k]) for k in range(3)])
    a = np.array([np.interp(max(s - 1.0, 0.0), cum, line[:, k]) for k in range(2)])
    b = np.array([np.interp(min(s + 1.0, cum[-1]), cum, line[:, k]) for k in range(2)])
    return p, math.atan2(b[1] - a[1], b[0] - a[0])


class _Kept:
    """Kept poses on a grid of cells ``radius`` wide, for the "already covered" test."""

    def __init__(self, radius_m: float, any_heading: bool) -> None:
        self.r, self.any_heading = radius_m, any_heading
        self.cells: dict[tuple[int, int], list[tuple[float, float, float]]] = {}

    def covered(self, x: float, y: float, h: float) -> bool:
        cx, cy = int(math.floor(x / self.r)), int(math.floor(y / self.r))
        for i in (cx - 1, cx, cx + 1):
            for j in (cy - 1, cy, cy + 1):
                for px, py, ph in self.cells.get((i, j), ()):
                    if math.hypot(px - x, py - y) < self.r and (
                        self.any_heading or abs(math.remainder(ph - h, 2 * math.pi)) < SAME_DIRECTION_RAD
                    ):
                        return True
        return False

    def add(self, x: float, y: float, h: float) -> None:
        self.cells.setdefault((int(math.floor(x / self.r)), int(math.floor(y / self.r))), []).append((x, y, h))


def sample_drive_frames(lane_map: LaneMap, config: DriveSamplingConfig | None = None) -> list[Frame]:
    """Synthetic ego frames covering every vehicle-lane stretch of the map once per direction of travel."""
    config = config or DriveSamplingConfig()
    chains, _ = build_chains(lane_map.hd_map, LaneGraphConfig(lane_types=VEHICLE_TYPES))
    kept = _Kept(0.75 * config.spacing_m, any_heading=not config.both_directions)
    georef = lane_map.georef
    frames, seen_ids = [], set()
    for chain in chains:
        line = chain.centerline_city
        cum = cumulative_length_m(line[:, :2])
        if cum[-1] <= 0:
            continue
        for s in _stations(float(cum[-1]), config.spacing_m):
            p, heading = _pose_at(line, cum, float(s))
            if kept.covered(p[0], p[1], heading):
                continue
            arcs = chain.segment_arcs
            k = next((i for i, (a, b) in enumerate(arcs) if a - 1e-9 <= s <= b + 1e-9), len(arcs) - 1)
            seg_id = chain.segment_ids[k]
            s_seg = max(0.0, float(s) - chain.segment_arcs[k][0])
            frame_id = f"{lane_map.sha8}_{_UNSAFE.sub('-', lane_map.native_ids[seg_id])}_{int(round(s_seg))}"
            if frame_id in seen_ids:
                continue
            kept.add(p[0], p[1], heading)
            seen_ids.add(frame_id)
            lat_a, lon_a = georef.local_to_wgs84(p[0], p[1])
            lat, lon = float(lat_a), float(lon_a)
            frames.append(
                Frame(
                    frame_id=frame_id,
                    scenario_id=lane_map.sha8,
                    city=HDMAP_CITY,
                    kind=DRIVE_KIND,
                    timestep=None,
                    timestamp_ns=0,
                    city_x_m=float(p[0]),
                    city_y_m=float(p[1]),
                    city_z_m=float(p[2]),
                    city_heading_rad=heading,
                    lat_deg=lat,
                    lon_deg=lon,
                    heading_enu_rad=georef.local_heading_to_enu(heading, lat, lon),
                )
            )
    return _nearest_to_median(frames, config.max_frames) if config.max_frames else frames


def _nearest_to_median(frames: list[Frame], n: int) -> list[Frame]:
    """The ``n`` frames nearest the median frame position (ties by id), in their original order."""
    if len(frames) <= n:
        return frames
    xy = np.array([[f.city_x_m, f.city_y_m] for f in frames])
    d = np.hypot(*(xy - np.median(xy, axis=0)).T)
    keep = set(sorted(range(len(frames)), key=lambda i: (round(float(d[i]), 6), frames[i].frame_id))[:n])
    return [f for i, f in enumerate(frames) if i in keep]


def frame_at_pose(
    lane_map: LaneMap, lat_deg: float, lon_deg: float, heading_enu_rad: float, frame_id: str | None = None
) -> Frame:
    """One frame at a WGS84 position and ENU heading (z: the map's ground height there)."""
    x_a, y_a = lane_map.georef.wgs84_to_local(lat_deg, lon_deg)
    x, y = float(x_a), float(y_a)
    heading = lane_map.georef.enu_heading_to_local(heading_enu_rad, lat_deg, lon_deg)
    return Frame(
        frame_id=frame_id or f"{lane_map.sha8}_{lat_deg:.7f}_{lon_deg:.7f}",
        scenario_id=lane_map.sha8,
        city=HDMAP_CITY,
        kind=DRIVE_KIND,
        timestep=None,
        timestamp_ns=0,
        city_x_m=x,
        city_y_m=y,
        city_z_m=lane_map.hd_map.ground_height_m(x, y),
        city_heading_rad=heading,
        lat_deg=float(lat_deg),
        lon_deg=float(lon_deg),
        heading_enu_rad=float(heading_enu_rad),
    )
