"""Simulated aerial imagery for real AV2 maps: merge the maps of one city, build the scene, render tiles.

AV2 lane-segment ids are unique per city, so the maps of several scenarios of a city merge into one
consistent scene (no seams where their areas overlap). The output folder gets ``imagery.json`` with the
label ``simulated``, the seed, the zoom and the georegistration offset that was applied.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_json
from ..av2.hd_map import HDMap, LinkRepairs
from ..geo.georef import CityGeoref
from . import SIMULATED_LABEL
from .aerial_renderer import RenderConfig, render_tiles
from .scene import build_scene


def merge_maps(maps: list[HDMap]) -> HDMap:
    lanes, areas, crossings = {}, {}, {}
    for m in maps:
        lanes.update(m.lane_segments)
        areas.update(m.drivable_areas)
        crossings.update(m.pedestrian_crossings)
    return HDMap(
        "+".join(Path(m.path).name for m in maps),
        lanes,
        areas,
        crossings,
        maps[0].city_code_in_name if maps else None,
        LinkRepairs(),
    )


def offset_for_seed(seed: int, max_offset_m: float = 2.0) -> tuple[float, float]:
    """The per-world georegistration error: uniform magnitude in [0, max], uniform direction."""
    rng = np.random.default_rng(seed + 7_777)
    r, a = float(rng.uniform(0, max_offset_m)), float(rng.uniform(0, 2 * math.pi))
    return (round(r * math.cos(a), 3), round(r * math.sin(a), 3))


def render_imagery_for_maps(
    map_paths: Sequence[str | Path],
    city: str,
    out: str | Path,
    seed: int = 0,
    zoom: int = 20,
    offset_m: tuple[float, float] | None = None,
    fmt: str = "folder",
) -> dict:
    maps = [HDMap.from_json_file(p) for p in map_paths]
    merged = merge_maps(maps)
    georef = CityGeoref.for_city(city)
    offset = offset_for_seed(seed) if offset_m is None else offset_m
    scene = build_scene(merged, seed)
    cfg = RenderConfig(zoom=zoom, offset_m=offset, seed=seed)
    out = Path(out)
    n = render_tiles(scene, georef, cfg, out, fmt)
    meta = {
        "label": SIMULATED_LABEL,
        "simulated": True,
        "renderer": "smart sim imagery",
        "city": georef.city.code,
        "hd_maps": [Path(p).name for p in map_paths],
        "seed": seed,
        "zoom": zoom,
        "tile_size_px": cfg.tile_size_px,
        "georegistration_offset_m": list(offset),
        "tiles": n,
    }
    meta_path = out / "imagery.json" if fmt == "folder" else out.with_suffix(".json")
    atomic_write_json(meta_path, meta)
    return meta
