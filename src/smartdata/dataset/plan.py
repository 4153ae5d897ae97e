"""Frame planning in the worker pool: poses, footprints and unique tile sets of every input.

Each worker samples the frames of a chunk of inputs and returns their city, their ego positions (for the
SD footprint cells) and, for network imagery, the set of tiles their crops read; the main process only
merges these. This is the same sampling and the same ``SatelliteCropper.tiles_for`` as the build, so the
planned tile set is exactly what the build reads. HD-map inputs are read and their drive frames synthesised
(``hdmap/drive_frames.py``); their frames' local positions are kept per map, for the simulated imagery.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..av2.frames import Frame, SamplingConfig, sample_frames
from ..errors import SmartDataError
from ..hdmap.detect import read_hd_map
from ..hdmap.drive_frames import DriveSamplingConfig, sample_drive_frames
from ..raster.bev_grid import BEVGrid
from ..raster.satellite_crop import SatelliteCropper
from ..tiles.provider import TileProvider
from ..tiles.tile_math import TileId
from .inputs import BuildInput, HDMapInput, input_key

CHUNK_INPUTS = 64


@dataclass(frozen=True)
class PlanRequest:
    rate_hz: float
    drop_still_m: float
    tile_size_px: int = 0  # 0: no tile set (simulated imagery)
    zoom: int = 20
    res_m_per_px: float = 0.2
    drive: DriveSamplingConfig | None = None  # HD-map inputs (None: the defaults)


@dataclass
class FramePlan:
    frames: int = 0
    frames_by_city: dict[str, int] = field(default_factory=dict)
    points_by_city: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # (lat_deg, lon_deg)
    city_by_input: dict[str, str] = field(default_factory=dict)  # input key → city code
    local_xy_by_map: dict[str, np.ndarray] = field(default_factory=dict)  # HD-map input key → frames' [N, 2] local m
    tiles: set[TileId] = field(default_factory=set)
    unreadable: int = 0
    seconds: float = 0.0


def _refuse_read(tile: TileId) -> bytes:
    raise SmartDataError(f"planning reads no tiles (asked for {tile})")


def input_frames(item: BuildInput, sampling: SamplingConfig, drive: DriveSamplingConfig | None) -> list[Frame]:
    """The frames a build makes of one input (SmartDataError when it cannot be read)."""
    if isinstance(item, HDMapInput):
        return sample_drive_frames(read_hd_map(item.path), drive or DriveSamplingConfig())
    return sample_frames(item, sampling)


def _plan_chunk(args: tuple[list[BuildInput], PlanRequest]) -> dict:
    items, req = args
    cropper = None
    if req.tile_size_px:
        provider = TileProvider("plan", "plan", req.tile_size_px, "", _refuse_read)
        cropper = SatelliteCropper(provider, req.zoom, BEVGrid(req.res_m_per_px))
    sampling = SamplingConfig(req.rate_hz, req.drop_still_m)
    lat: dict[str, list[float]] = {}
    lon: dict[str, list[float]] = {}
    cities: dict[str, str] = {}
    tiles: set[TileId] = set()
    local_xy: dict[str, np.ndarray] = {}
    unreadable = 0
    for item in items:
        try:
            frames = input_frames(item, sampling, req.drive)
        except SmartDataError:
            unreadable += 1  # reported with its reason by the task that reads it
            continue
        for f in frames:
            lat.setdefault(f.city, []).append(f.lat_deg)
            lon.setdefault(f.city, []).append(f.lon_deg)
            if cropper is not None:
                tiles.update(cropper.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad))
        if frames:
            cities[input_key(item)] = frames[0].city
        if frames and isinstance(item, HDMapInput):
            local_xy[input_key(item)] = np.array([[f.city_x_m, f.city_y_m] for f in frames])
    return {"lat": lat, "lon": lon, "cities": cities, "tiles": tiles, "unreadable": unreadable, "local_xy": local_xy}


def plan_frames(
    inputs: list[BuildInput], req: PlanRequest, workers: int, on_chunk: Callable[[int], None] | None = None
) -> FramePlan:
    """Plan every input; chunks of ``CHUNK_INPUTS`` run in a process pool of ``workers``."""
    t0 = time.perf_counter()
    chunks = [(inputs[i : i + CHUNK_INPUTS], req) for i in range(0, len(inputs), CHUNK_INPUTS)]
    plan = FramePlan()
    lat: dict[str, list[np.ndarray]] = {}
    lon: dict[str, list[np.ndarray]] = {}

    def merge(part: dict, n_inputs: int) -> None:
        for city in part["lat"]:
            lat.setdefault(city, []).append(np.asarray(part["lat"][city]))
            lon.setdefault(city, []).append(np.asarray(part["lon"][city]))
        plan.city_by_input.update(part["cities"])
        plan.local_xy_by_map.update(part["local_xy"])
        plan.tiles |= part["tiles"]
        plan.unreadable += part["unreadable"]
        if on_chunk:
            on_chunk(n_inputs)

    if workers <= 1 or len(chunks) <= 1:
        for c in chunks:
            merge(_plan_chunk(c), len(c[0]))
    else:
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            for c, part in zip(chunks, pool.map(_plan_chunk, chunks)):
                merge(part, len(c[0]))
    for city in sorted(lat):
        plan.points_by_city[city] = (np.concatenate(lat[city]), np.concatenate(lon[city]))
        plan.frames_by_city[city] = len(plan.points_by_city[city][0])
    plan.frames = sum(plan.frames_by_city.values())
    plan.seconds = time.perf_counter() - t0
    return plan
