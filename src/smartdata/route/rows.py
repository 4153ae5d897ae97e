"""Schema-v1 rows for the poses of a route, through the very code of ``smart dataset build``.

The poses become ``Frame``s (city frame from the HD map's city when one is given, else the route's local frame),
and then everything is the build's: the tile plan and prefetch of a network source (``max_tiles``, retries,
cache) or the simulated imagery rendered from the HD maps (``cache/sim_imagery/<city>-<hash>``, shared with the
build), the Overpass prefetch or the regional OSM file, and the rows themselves (``dataset.task._rows``: satellite
crop, SD crop, and the ground-truth lane graph of the HD map when one is given, else no lanes). A pose whose crop
cannot be made (outside the OSM extract, a tile the server refused) is skipped with its reason, as in a build.

``write_pose_dataset`` writes such rows as a dataset folder (shards + ``manifest.json``), so that ``smart
predict`` and ``smart eval`` run on exactly the route's poses.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from rich.console import Console

from ..atomic import atomic_write_json
from ..av2.frames import Frame
from ..av2.hd_map import HDMap
from ..av2.inputs import SCENARIO, AV2Input
from ..dataset.build import _network_imagery, _prefetch_overpass, _sim_imagery, plan_request
from ..dataset.pipeline_config import ImagerySettings, PipelineConfig, SDSettings
from ..dataset.plan import FramePlan
from ..dataset.plan_report import make_plan_report, print_plan
from ..dataset.sd_extracts import SDPlan, prepare_extracts
from ..dataset.task import ImageryPlan, _rows, _sd_index
from ..errors import ConfigError
from ..geo.georef import CityGeoref, wrap_angle_rad
from ..geo.sim_world import ensure_sim_city, find_world_file
from ..raster.bev_grid import BEVGrid
from ..raster.satellite_crop import SatelliteCropper
from ..sd.osm_file import is_osm_file
from ..sd.regional_index import RegionalSDIndex
from ..sd.source import is_overpass
from ..shards.schema import SCHEMA_VERSION
from ..shards.writer import file_sha256, write_shard
from ..sim.imagery import merge_maps
from ..tiles.provider import TileProvider
from ..tiles.tile_math import TileId
from .poses import RoutePoses

ROUTE_KIND = "route"
ROWS_PER_BLOCK = 64  # rows are made (and held) this many at a time


@dataclass(frozen=True)
class RouteSourceSettings:
    """Where a route's crops come from: the same names as a pipeline's ``[sd]`` and ``[imagery]``."""

    sd: str  # an OSM file (.osm, .osm.pbf) or overpass[:URL]
    imagery: str = "simulated"  # simulated (needs hd_maps), mapbox[:tileset][@2x], an XYZ template, .mbtiles, folder
    hd_maps: tuple[str, ...] = ()  # AV2 map JSONs: ground truth (and the simulated imagery's scene)
    city: str = ""  # the maps' city code (default: SIM inside a simulated world, else from the map's name)
    cache_root: str = "cache"
    zoom: int = 20
    res_m_per_px: float = 0.2
    jpeg_quality: int = 90
    seed: int = 0
    highways: str = "drivable"
    cache_only: bool = False

    def pipeline(self, name: str) -> PipelineConfig:
        return PipelineConfig(
            name=name,
            roots=(),
            sd=SDSettings(source=self.sd, highways=self.highways, cache_only=self.cache_only),
            imagery=ImagerySettings(
                source=self.imagery,
                zoom=self.zoom,
                res_m_per_px=self.res_m_per_px,
                jpeg_quality=self.jpeg_quality,
                seed=self.seed,
                cache_only=self.cache_only,
            ),
            cache_root=self.cache_root,
        )


@dataclass
class RouteRows:
    """A route's frames with their sources ready (tiles fetched, imagery rendered); rows made block by block."""

    route_id: str
    frames: list[Frame]
    cfg: PipelineConfig
    hd_map: HDMap
    map_source: str
    imagery: ImageryPlan
    index: RegionalSDIndex
    skipped: list[dict] = field(default_factory=list)

    @property
    def city(self) -> str:
        return self.frames[0].city if self.frames else ""

    @property
    def sat_source(self) -> str:
        return self.imagery.for_city(self.city)[1]

    def blocks(self, size: int = ROWS_PER_BLOCK) -> Iterator[list[dict]]:
        """Rows of consecutive poses, ``size`` poses at a time (skipped poses land in ``skipped``)."""
        for a in range(0, len(self.frames), size):
            yield _rows(
                self.route_id,
                self.frames[a : a + size],
                self.hd_map,
                self.index,
                self.map_source,
                self.cfg,
                self.imagery,
                self.skipped,
                False,
            )


def route_id_of(route_path: str | Path, spacing_m: float, lateral_offset_m: float) -> str:
    """sha256[:8] of the route file's bytes and the sampling: the poses' scenario id and frame-id prefix."""
    h = hashlib.sha256(Path(route_path).read_bytes())
    h.update(f"spacing={spacing_m!r};offset={lateral_offset_m!r}".encode())
    return h.hexdigest()[:8]


def prepare_route_rows(
    poses: RoutePoses, route_id: str, settings: RouteSourceSettings, console: Console | None = None
) -> RouteRows:
    console = console or Console(stderr=True)
    _check_sd(settings.sd)
    maps = [Path(m) for m in settings.hd_maps]
    hd_map = merge_maps([HDMap.from_json_file(m) for m in maps]) if maps else HDMap("none", {}, {}, {})
    city = _city(settings, maps, hd_map)
    if settings.imagery == "simulated" and not maps:
        raise ConfigError(
            "--imagery simulated renders the imagery from HD maps: give --hdmap (AV2 map JSON), or a tile source "
            "(mapbox, an XYZ template, an .mbtiles file, a tile folder)"
        )
    frames = _frames(poses, route_id, city, hd_map if maps else None)
    cfg = settings.pipeline(f"route-{route_id}")
    inputs = [AV2Input(SCENARIO, m.parent, m, m) for m in maps]
    plan = FramePlan(
        frames=len(frames),
        frames_by_city={city: len(frames)},
        points_by_city={city: (poses.lat_deg, poses.lon_deg)},
        city_by_input={str(m.parent): city for m in maps},
    )
    if settings.imagery == "simulated":
        imagery = _sim_imagery(cfg, inputs, plan, console)
    else:
        size = plan_request(cfg).tile_size_px
        if size:  # 0: a georeferenced image (orthophoto), cut directly, no tiles to plan
            planner = SatelliteCropper(TileProvider("plan", "plan", size, "", _no_read), cfg.imagery.zoom,
                                       BEVGrid(cfg.imagery.res_m_per_px))  # fmt: skip
            for f in frames:
                plan.tiles.update(planner.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad))
        report = make_plan_report(cfg, len(inputs), plan)
        if report.tiles_to_fetch or report.over_max_tiles:
            print_plan(report, console)
        imagery = _network_imagery(cfg, plan, report, console)
    sd = SDPlan()
    if is_overpass(cfg.sd.source):
        _prefetch_overpass(cfg, plan)
    else:
        sd, clips = prepare_extracts(
            cfg,
            plan.points_by_city,
            on_clip=lambda j: console.print(f"clipping the route's SD roads from {j.source}"),
        )
    index = _sd_index(cfg, None, frames, sd)
    map_source = "+".join(f"av2:sha256:{file_sha256(m)}" for m in maps) or "none"
    return RouteRows(route_id, frames, cfg, hd_map, map_source, imagery, index)


def _no_read(tile: TileId) -> bytes:
    raise ConfigError(f"planning reads no tiles (asked for {tile})")


def _check_sd(sd: str) -> None:
    if not (is_overpass(sd) or Path(sd).is_dir() or (Path(sd).is_file() and is_osm_file(Path(sd)))):
        raise ConfigError(
            f"--sd {sd!r}: give an OSM file (.osm, .osm.pbf), a folder of OSM files or overpass[:URL], "
            "as a pipeline's [sd] source"
        )


def _city(settings: RouteSourceSettings, maps: list[Path], hd_map: HDMap) -> str:
    if settings.city:
        return settings.city.upper()
    if maps and find_world_file(maps[0]) is not None:
        return ensure_sim_city(maps[0]).code
    if hd_map.city_code_in_name:
        return hd_map.city_code_in_name
    if maps:
        raise ConfigError(f"{maps[0].name}: the map does not name its city; give --city (ATX, DTW, MIA, PAO, PIT, WDC)")
    return ""


def _frames(poses: RoutePoses, route_id: str, city: str, hd_map: HDMap | None) -> list[Frame]:
    """Pose k → frame ``<route_id>_<k:05d>``: in the city frame when the city is known, else the local frame."""
    if city:
        georef = CityGeoref.for_city(city)
        x, y = georef.wgs84_to_city(poses.lat_deg, poses.lon_deg)
        heading = [
            georef.enu_heading_to_city(float(h), float(a), float(o))
            for h, a, o in zip(poses.heading_enu_rad, poses.lat_deg, poses.lon_deg)
        ]
    else:
        x, y = poses.x_m, poses.y_m
        heading = [wrap_angle_rad(float(h)) for h in poses.heading_local_rad]
    frames = []
    for k in range(len(poses)):
        z = hd_map.ground_height_m(float(x[k]), float(y[k])) if hd_map is not None and hd_map.lane_segments else 0.0
        frames.append(
            Frame(
                frame_id=f"{route_id}_{k:05d}",
                scenario_id=route_id,
                city=city,
                kind=ROUTE_KIND,
                timestep=None,
                timestamp_ns=0,
                city_x_m=float(x[k]),
                city_y_m=float(y[k]),
                city_z_m=float(z),
                city_heading_rad=float(heading[k]),
                lat_deg=float(poses.lat_deg[k]),
                lon_deg=float(poses.lon_deg[k]),
                heading_enu_rad=float(poses.heading_enu_rad[k]),
            )
        )
    return frames


def write_pose_dataset(out: str | Path, blocks: Iterable[list[dict]], name: str, sources: dict) -> dict:
    """A dataset folder of the rows (one shard per block, written atomically, ``manifest.json`` last)."""
    out = Path(out)
    (out / "shards").mkdir(parents=True, exist_ok=True)
    shards: list[dict[str, Any]] = []
    for k, rows in enumerate(blocks):
        if rows:
            rel = f"shards/part-{k:05d}.parquet"
            shards.append({"path": rel, **write_shard(out / rel, rows, ROWS_PER_BLOCK)})
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "name": name,
        "sources": sources,
        "counts": {"frames": sum(s["rows"] for s in shards), "shards": len(shards)},
        "shards": shards,
    }
    atomic_write_json(out / "manifest.json", manifest)
    return manifest
