"""One build task: a few inputs (scenarios / sensor logs / HD maps) → one shard of schema-v1 rows.

Runs in a worker process (local pool or Ray). Sources are opened once per worker and reused: the
regional SD index, the satellite cropper (with its decoded-tile LRU). Tiles were fetched before the
tasks started, so workers read them in cache-only mode and never touch the network. With per-city SD
sources a worker loads only the clipped extract of its frames' city (``sd_extracts.py``), so its memory
does not depend on the size of the state extract the roads came from. The record keeps the worker's
peak RSS (``ru_maxrss``) for the manifest's build section.

HD-map inputs: the map is read by content (a malformed map skips the input with its reason), frames are
synthesised along its lanes, ``city`` is ``HDMAP`` and the frame's ``city_*`` fields are in the map's local
frame (the ground truth comes from the same frame, so nothing else changes). ``[sd] source = "derived"`` uses
the map's own degraded roads (``hdmap/derived_sd.py``). Every row says where its lanes came from
(``map_source``: ``<format>:sha256:<hex>`` of the map file, ``av2:sha256:<hex>`` for AV2) and its SD roads
(``sd_source``); ``simulated`` is true when the imagery or the SD roads were made by the project.
"""

from __future__ import annotations

import resource
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..av2.frames import Frame, SamplingConfig, sample_frames
from ..av2.hd_map import HDMap
from ..av2.inputs import AV2Input
from ..av2.lane_graph import LaneGraphConfig, build_chains, lane_graph_for_frame
from ..errors import SmartDataError
from ..geometry.region import DEFAULT_REGION
from ..hdmap.derived_sd import derived_sd_roads
from ..hdmap.detect import read_hd_map
from ..hdmap.drive_frames import DriveSamplingConfig, sample_drive_frames
from ..orthophoto.mosaic import is_orthophoto_source, open_orthophoto
from ..raster.bev_grid import BEVGrid
from ..raster.ego_geodesy import ego_to_lonlat
from ..raster.orthophoto_crop import OrthophotoCropper
from ..raster.satellite_crop import SatelliteCropper, encode_rgb_jpeg
from ..registration.marking_correlation import ego_shift_m
from ..sd.attributes import highway_filter
from ..sd.osm_file import is_osm_file, read_osm_file
from ..sd.regional_index import RegionalSDIndex
from ..sd.source import load_roads_for_points
from ..shards.writer import file_sha256, write_shard
from ..sim import SIMULATED_LABEL
from ..storage.location import as_location, local_copy
from ..storage.object_writes import write_json
from ..tiles.provider import open_tile_provider
from ..tiles.redact import redact_text
from .inputs import BuildInput, HDMapInput, input_key
from .pipeline_config import DERIVED, PER_INPUT, PipelineConfig
from .sd_extracts import SDPlan, uses_extracts

FOOTPRINT_RADIUS_M = DEFAULT_REGION.footprint_radius_m


@dataclass(frozen=True)
class ImageryPlan:
    """Which tile source each city (or HD map) reads, and how it is labelled in the rows (``sat_source``)."""

    spec_by_city: dict[str, str]
    label_by_city: dict[str, str]
    simulated: bool
    default_spec: str = ""
    default_label: str = ""
    spec_by_input: dict[str, str] = field(default_factory=dict)  # HD-map input key → its own rendered tiles
    label_by_input: dict[str, str] = field(default_factory=dict)
    tile_failures: dict[str, str] = field(default_factory=dict)  # "z/x/y" → what the server answered in prefetch
    offset_by_city: dict[str, tuple[float, float]] = field(default_factory=dict)  # crops cut registered (e, n m)

    def for_city(self, city: str) -> tuple[str, str]:
        return self.spec_by_city.get(city, self.default_spec), self.label_by_city.get(city, self.default_label)

    def for_input(self, key: str, city: str) -> tuple[str, str]:
        if key in self.spec_by_input:
            return self.spec_by_input[key], self.label_by_input[key]
        return self.for_city(city)


@dataclass(frozen=True)
class TaskSpec:
    task_id: int
    inputs: tuple[BuildInput, ...]
    config: PipelineConfig
    imagery: ImageryPlan
    out_dir: str
    strict: bool = False
    sd: SDPlan = field(default_factory=SDPlan)


@dataclass
class TaskRecord:
    task_id: int
    shard: str | None
    rows: int
    bytes: int
    sha256: str | None
    frames_skipped: int
    skipped: list[dict] = field(default_factory=list)
    worker_peak_rss_mb: float = 0.0
    hd_maps: list[dict] = field(default_factory=list)  # HD-map inputs read: input, format, map_source, frames

    def to_json(self) -> dict:
        return dict(self.__dict__)


_WORKER: dict = {}  # per-process caches: SD indexes and croppers


class NoSDSource(SmartDataError):
    """The frames' city has no SD source (per-city tables and folders)."""


def _sd_index(cfg: PipelineConfig, item: BuildInput | None, frames: list[Frame], sd: SDPlan) -> RegionalSDIndex:
    """The SD roads around ``frames`` of ``item`` (None: a route's poses, no input folder)."""
    src = cfg.sd.source
    if src == DERIVED:
        where = input_key(item) if item is not None else "route"
        raise SmartDataError(f'{where}: [sd] source = "derived" needs an HD-map input')
    if src == PER_INPUT and isinstance(item, HDMapInput):
        raise SmartDataError(
            f'{item.path}: [sd] source = "per-input" needs an AV2 input folder; give an HD map '
            'an OSM file or folder, "overpass" or "derived"'
        )
    if frames and uses_extracts(cfg):
        city = frames[0].city
        if city not in sd.path_by_city:
            raise NoSDSource(sd.reason_by_city.get(city, f"no SD extract was prepared for city {city}"))
        key = ("file", sd.path_by_city[city])
    elif src == "per-input" and isinstance(item, AV2Input):  # an HD map was refused above
        files = sorted(p for p in item.folder.iterdir() if is_osm_file(p.name) and p.is_file())
        if not files:
            raise SmartDataError(
                f"{item.folder}: no OSM file (*.osm, *.osm.pbf) in the input folder (sd.source = per-input)"
            )
        key = ("file", str(local_copy(files[0], cfg.cache_root)))  # osmium reads local files: objects are copied
    elif src.startswith("overpass") or not frames:
        key = None
    else:
        key = ("file", src)
    if key is not None:
        if key not in _WORKER:
            if len([k for k in _WORKER if isinstance(k, tuple) and k[0] == "file"]) > 8:
                for k in [k for k in _WORKER if isinstance(k, tuple) and k[0] == "file"]:
                    del _WORKER[k]
            _WORKER[key] = RegionalSDIndex(read_osm_file(key[1]), highway_filter(cfg.sd.highways))
        return _WORKER[key]
    roads = load_roads_for_points(
        src,
        np.array([f.lat_deg for f in frames]),
        np.array([f.lon_deg for f in frames]),
        cfg.sd.margin_m,
        Path(cfg.cache_root) / "overpass",
        cache_only=True,
    )
    return RegionalSDIndex(roads, highway_filter(cfg.sd.highways))


def _cropper(cfg: PipelineConfig, spec: str) -> SatelliteCropper | OrthophotoCropper:
    key = ("sat", spec)
    if key not in _WORKER:
        grid = BEVGrid(cfg.imagery.res_m_per_px)
        if is_orthophoto_source(spec):  # a georeferenced image or folder of them: no tiles, the image's own pixels
            _WORKER[key] = OrthophotoCropper(open_orthophoto(spec), grid)
        else:
            provider = open_tile_provider(spec, cfg.cache_root, cache_only=True)
            _WORKER[key] = SatelliteCropper(provider, cfg.imagery.zoom, grid)
    return _WORKER[key]


def build_rows_for_input(
    item: BuildInput,
    cfg: PipelineConfig,
    imagery: ImageryPlan,
    skipped: list[dict],
    strict: bool,
    sd: SDPlan | None = None,
    hd_maps: list[dict] | None = None,
) -> list[dict]:
    """The rows of one input (SmartDataError when the input cannot be read at all)."""
    if isinstance(item, HDMapInput):
        lane_map = read_hd_map(item.path)
        frames = sample_drive_frames(lane_map, cfg.drive or DriveSamplingConfig())
        map_source = f"{lane_map.format}:sha256:{lane_map.sha256}"
        if hd_maps is not None:
            hd_maps.append(
                {
                    "input": str(item.path),
                    "format": lane_map.format,
                    "map_source": map_source,
                    "frames": len(frames),
                    "notes": list(lane_map.notes),
                }
            )
        hd_map = lane_map.hd_map
    else:
        lane_map = None
        hd_map = HDMap.from_json_file(item.map_path)
        frames = sample_frames(item, SamplingConfig(cfg.rate_hz, cfg.drop_still_m), hd_map)
        map_source = f"av2:sha256:{file_sha256(item.map_path)}"
    if not frames:
        return []
    key = input_key(item)
    try:
        if cfg.sd.source == DERIVED and lane_map is not None:
            index = RegionalSDIndex(derived_sd_roads(lane_map), highway_filter(cfg.sd.highways))  # once per map
        else:
            index = _sd_index(cfg, item, frames, sd or SDPlan())
    except NoSDSource as exc:
        if strict:
            raise
        skipped.extend({"input": key, "frame_id": f.frame_id, "reason": str(exc)} for f in frames)
        return []
    return _rows(key, frames, hd_map, index, map_source, cfg, imagery, skipped, strict)


def _rows(
    key: str,
    frames: list[Frame],
    hd_map: HDMap,
    index: RegionalSDIndex,
    map_source: str,
    cfg: PipelineConfig,
    imagery: ImageryPlan,
    skipped: list[dict],
    strict: bool,
) -> list[dict]:
    lg_cfg = LaneGraphConfig(include_bike=cfg.include_bike)
    chains = build_chains(hd_map, lg_cfg)
    sd_simulated = index.source.startswith(SIMULATED_LABEL)
    rows = []
    for f in frames:
        if not index.covers(f.lat_deg, f.lon_deg, FOOTPRINT_RADIUS_M + cfg.sd.margin_m):
            reason = f"frame outside the OSM extract of {index.source}"
            if strict:
                raise SmartDataError(f"{f.frame_id}: {reason}")
            skipped.append({"input": key, "frame_id": f.frame_id, "reason": reason})
            continue
        spec, label = imagery.for_input(key, f.city)
        offset = imagery.offset_by_city.get(f.city, (0.0, 0.0))
        try:
            rgb = _cropper(cfg, spec).crop(*registered_pose(f, offset))
        except SmartDataError as exc:
            if strict:
                raise
            tile = getattr(exc, "tile", None)
            answer = imagery.tile_failures.get(f"{tile.z}/{tile.x}/{tile.y}") if tile is not None else None
            reason = f"imagery: {answer}" if answer else f"imagery: {exc}"
            skipped.append({"input": key, "frame_id": f.frame_id, "reason": reason})
            continue
        graph = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id, lg_cfg, _chains=chains)
        crop = index.crop(f.lat_deg, f.lon_deg, f.heading_enu_rad, f.frame_id, margin_m=cfg.sd.margin_m)
        rows.append(
            {
                "frame_id": f.frame_id,
                "scenario_id": f.scenario_id,
                "city": f.city,
                "timestamp_ns": f.timestamp_ns,
                "lat_deg": f.lat_deg,
                "lon_deg": f.lon_deg,
                "heading_enu_rad": f.heading_enu_rad,
                "city_x_m": f.city_x_m,
                "city_y_m": f.city_y_m,
                "city_heading_rad": f.city_heading_rad,
                "sat_jpeg": encode_rgb_jpeg(rgb, cfg.imagery.jpeg_quality),
                "sat_source": label,
                "sd_points": [p.points_xy.tolist() for p in crop.polylines],
                "sd_highway": [p.attributes.highway for p in crop.polylines],
                "sd_lanes": [p.attributes.lanes for p in crop.polylines],
                "sd_oneway": [p.attributes.oneway for p in crop.polylines],
                "lane_points": [lane.points.astype(np.float32).tolist() for lane in graph.lanes],
                "lane_type": [lane.lane_type for lane in graph.lanes],
                "lane_is_intersection": [lane.is_intersection for lane in graph.lanes],
                "lane_succ": graph.successors(),
                "timestep": -1 if f.timestep is None else f.timestep,
                "sat_res_m_per_px": cfg.imagery.res_m_per_px,
                "sd_way_id": [p.way_id for p in crop.polylines],
                "sd_road_class": [p.attributes.road_class for p in crop.polylines],
                "simulated": imagery.simulated or sd_simulated,
                "map_source": map_source,
                "sd_source": _sd_label(index.source),
                "sat_offset_east_m": offset[0],
                "sat_offset_north_m": offset[1],
            }
        )
    return rows


def registered_pose(f: Frame, offset_m: tuple[float, float]) -> tuple[float, float, float]:
    """(lat, lon, ENU heading) to cut ``f``'s crop at so that it shows the imagery registered to the map: the pose
    moved by the ego shift R(−yaw)·o of the area's offset o (``[imagery] register`` / ``offsets_m``); the crop's
    affine is then fitted through the moved control points, exactly (no resampling of a cut crop)."""
    if offset_m == (0.0, 0.0):
        return f.lat_deg, f.lon_deg, f.heading_enu_rad
    dx, dy = ego_shift_m(offset_m[0], offset_m[1], f.city_heading_rad)
    lon, lat = ego_to_lonlat(dx, dy, f.lat_deg, f.lon_deg, f.heading_enu_rad)
    return float(lat[0]), float(lon[0]), f.heading_enu_rad


def _sd_label(source: str) -> str:
    """The SD source as rows name it: a label as is, a file by its name (never a user's absolute path)."""
    p = Path(source)
    return p.name if p.is_absolute() else redact_text(source)


def run_task(spec: TaskSpec) -> dict:
    """Build, write the shard atomically, then record the task as done (in that order)."""
    out = as_location(spec.out_dir)
    skipped: list[dict] = []
    rows: list[dict] = []
    hd_maps: list[dict] = []
    for item in spec.inputs:
        try:
            rows.extend(build_rows_for_input(item, spec.config, spec.imagery, skipped, spec.strict, spec.sd, hd_maps))
        except SmartDataError as exc:
            if spec.strict:
                raise
            skipped.append({"input": input_key(item), "frame_id": None, "reason": str(exc)})
    rows.sort(key=lambda r: r["frame_id"])
    shard_rel: str | None = None
    n_rows, n_bytes, sha256 = 0, 0, None
    if rows:
        shard_rel = f"shards/part-{spec.task_id:05d}.parquet"
        info = write_shard(out / shard_rel, rows, spec.config.row_group_rows)
        n_rows, n_bytes, sha256 = info["rows"], info["bytes"], info["sha256"]
    record = TaskRecord(
        spec.task_id,
        shard_rel,
        n_rows,
        n_bytes,
        sha256,
        sum(1 for s in skipped if s["frame_id"]),
        skipped,
        round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        hd_maps,
    )
    write_json(out / "_progress" / f"task-{spec.task_id:05d}.json", record.to_json())
    return record.to_json()
