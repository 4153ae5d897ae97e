"""Simulated aerial tiles for an HD map of any format, rendered only around the frames a build keeps.

The map's lanes within ``near_m`` of a frame position (local frame) make the scene (``sim/scene.py``); the
renderer draws every tile within 70 m of that scene's asphalt (``ZONE_M``), so each frame's crop (56 m from
its ego at most) is covered whatever its heading. Tiles are placed through the map's own georeference
(:class:`MapGeoref`), not an AV2 city frame. The folder gets ``imagery.json`` labelled ``simulated``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from ..atomic import atomic_write_json
from ..av2.hd_map import HDMap
from ..geometry.region import DEFAULT_REGION
from ..sim import SIMULATED_LABEL
from ..sim.aerial_renderer import RenderConfig, render_tiles
from ..sim.imagery import offset_for_seed
from ..sim.scene import build_scene
from .lane_map import LaneMap

NEAR_M = DEFAULT_REGION.footprint_radius_m + 10.0  # lanes this close to a frame appear in its crop


@dataclass(frozen=True)
class LocalFrameGeoref:
    """The renderer's georeference interface (``city_to_wgs84`` / ``wgs84_to_city``) over a map's local frame."""

    lane_map: LaneMap

    def city_to_wgs84(self, x_m: npt.ArrayLike, y_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        return self.lane_map.georef.local_to_wgs84(x_m, y_m)

    def wgs84_to_city(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        return self.lane_map.georef.wgs84_to_local(lat_deg, lon_deg)


def lanes_near(lane_map: LaneMap, xy_m: np.ndarray, near_m: float = NEAR_M) -> HDMap:
    """The map restricted to the lanes (and crosswalks) with a point within ``near_m`` of one of ``xy_m`` [N, 2]."""
    hd = lane_map.hd_map
    if len(xy_m) == 0:
        return HDMap(hd.path, {}, {}, {})
    tree = cKDTree(np.asarray(xy_m, dtype=np.float64)[:, :2])

    def near(points: np.ndarray) -> bool:
        d, _ = tree.query(points[:, :2], distance_upper_bound=near_m)
        return bool(np.any(np.isfinite(d)))

    lanes = {k: ls for k, ls in hd.lane_segments.items() if near(np.concatenate([ls.left_boundary, ls.right_boundary]))}
    crossings = {k: pc for k, pc in hd.pedestrian_crossings.items() if near(np.concatenate([pc.edge1, pc.edge2]))}
    return HDMap(hd.path, lanes, {}, crossings)


def render_lane_map_imagery(
    lane_map: LaneMap, frames_xy_m: np.ndarray, out: str | Path, seed: int = 0, zoom: int = 20
) -> dict:
    """Render the tiles around ``frames_xy_m`` (local metres, [N, 2]) into the folder ``out``; returns its metadata."""
    sub = lanes_near(lane_map, frames_xy_m)
    offset = offset_for_seed(seed)
    cfg = RenderConfig(zoom=zoom, offset_m=offset, seed=seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = render_tiles(build_scene(sub, seed), LocalFrameGeoref(lane_map), cfg, out, "folder")
    meta = {
        "label": SIMULATED_LABEL,
        "simulated": True,
        "renderer": "smart sim imagery (HD map)",
        "hd_map": Path(lane_map.path).name,
        "map_format": lane_map.format,
        "map_sha256": lane_map.sha256,
        "lanes_rendered": len(sub.lane_segments),
        "frames": int(len(frames_xy_m)),
        "seed": seed,
        "zoom": zoom,
        "tile_size_px": cfg.tile_size_px,
        "georegistration_offset_m": list(offset),
        "tiles": n,
    }
    atomic_write_json(out / "imagery.json", meta)
    return meta
