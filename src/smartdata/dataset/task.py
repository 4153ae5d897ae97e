"""One build task: a few inputs (scenarios / sensor logs) → one shard of schema-v1 rows.

Runs in a worker process (local pool or Ray). Sources are opened once per worker and reused: the
regional SD index, the satellite cropper (with its decoded-tile LRU). Tiles were fetched before the
tasks started, so workers read them in cache-only mode and never touch the network. With per-city SD
sources a worker loads only the clipped extract of its frames' city (``sd_extracts.py``), so its memory
does not depend on the size of the state extract the roads came from. The record keeps the worker's
peak RSS (``ru_maxrss``) for the manifest's build section.
"""

from __future__ import annotations

import resource
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_json
from ..av2.frames import SamplingConfig, sample_frames
from ..av2.hd_map import HDMap
from ..av2.inputs import AV2Input
from ..av2.lane_graph import LaneGraphConfig, build_chains, lane_graph_for_frame
from ..errors import SmartDataError
from ..geometry.region import DEFAULT_REGION
from ..raster.bev_grid import BEVGrid
from ..raster.satellite_crop import SatelliteCropper, encode_rgb_jpeg
from ..sd.attributes import highway_filter
from ..sd.osm_file import is_osm_file, read_osm_file
from ..sd.regional_index import RegionalSDIndex
from ..sd.source import load_roads_for_points
from ..shards.writer import write_shard
from ..tiles.provider import open_tile_provider
from .pipeline_config import PipelineConfig
from .sd_extracts import SDPlan, uses_extracts

FOOTPRINT_RADIUS_M = DEFAULT_REGION.footprint_radius_m


@dataclass(frozen=True)
class ImageryPlan:
    """Which tile source each city reads, and how it is labelled in the rows (``sat_source``)."""

    spec_by_city: dict[str, str]
    label_by_city: dict[str, str]
    simulated: bool
    default_spec: str = ""
    default_label: str = ""

    def for_city(self, city: str) -> tuple[str, str]:
        return self.spec_by_city.get(city, self.default_spec), self.label_by_city.get(city, self.default_label)


@dataclass(frozen=True)
class TaskSpec:
    task_id: int
    inputs: tuple[AV2Input, ...]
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

    def to_json(self) -> dict:
        return dict(self.__dict__)


_WORKER: dict = {}  # per-process caches: SD indexes and croppers


class NoSDSource(SmartDataError):
    """The frames' city has no SD source (per-city tables and folders)."""


def _sd_index(cfg: PipelineConfig, item: AV2Input, frames, sd: SDPlan) -> RegionalSDIndex:
    src = cfg.sd.source
    if frames and uses_extracts(cfg):
        city = frames[0].city
        if city not in sd.path_by_city:
            raise NoSDSource(sd.reason_by_city.get(city, f"no SD extract was prepared for city {city}"))
        key = ("file", sd.path_by_city[city])
    elif src == "per-input":
        files = sorted(p for p in item.folder.iterdir() if p.is_file() and is_osm_file(p))
        if not files:
            raise SmartDataError(f"{item.folder}: no OSM file (*.osm, *.osm.pbf) in the input folder (sd.source = per-input)")
        key = ("file", str(files[0]))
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
    roads = load_roads_for_points(src, np.array([f.lat_deg for f in frames]), np.array([f.lon_deg for f in frames]), cfg.sd.margin_m,
                                  Path(cfg.cache_root) / "overpass", cache_only=True)
    return RegionalSDIndex(roads, highway_filter(cfg.sd.highways))


def _cropper(cfg: PipelineConfig, spec: str) -> SatelliteCropper:
    key = ("sat", spec)
    if key not in _WORKER:
        provider = open_tile_provider(spec, cfg.cache_root, cache_only=True)
        _WORKER[key] = SatelliteCropper(provider, cfg.imagery.zoom, BEVGrid(cfg.imagery.res_m_per_px))
    return _WORKER[key]


def build_rows_for_input(item: AV2Input, cfg: PipelineConfig, imagery: ImageryPlan, skipped: list[dict], strict: bool,
                         sd: SDPlan | None = None) -> list[dict]:
    hd_map = HDMap.from_json_file(item.map_path)
    frames = sample_frames(item, SamplingConfig(cfg.rate_hz, cfg.drop_still_m), hd_map)
    if not frames:
        return []
    try:
        index = _sd_index(cfg, item, frames, sd or SDPlan())
    except NoSDSource as exc:
        if strict:
            raise
        skipped.extend({"input": str(item.folder), "frame_id": f.frame_id, "reason": str(exc)} for f in frames)
        return []
    lg_cfg = LaneGraphConfig(include_bike=cfg.include_bike)
    chains = build_chains(hd_map, lg_cfg)
    rows = []
    for f in frames:
        if not index.covers(f.lat_deg, f.lon_deg, FOOTPRINT_RADIUS_M + cfg.sd.margin_m):
            reason = f"frame outside the OSM extract of {index.source}"
            if strict:
                raise SmartDataError(f"{f.frame_id}: {reason}")
            skipped.append({"input": str(item.folder), "frame_id": f.frame_id, "reason": reason})
            continue
        spec, label = imagery.for_city(f.city)
        try:
            rgb = _cropper(cfg, spec).crop(f.lat_deg, f.lon_deg, f.heading_enu_rad)
        except SmartDataError as exc:
            if strict:
                raise
            skipped.append({"input": str(item.folder), "frame_id": f.frame_id, "reason": f"imagery: {exc}"})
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
                "simulated": imagery.simulated,
            }
        )
    return rows


def run_task(spec: TaskSpec) -> dict:
    """Build, write the shard atomically, then record the task as done (in that order)."""
    out = Path(spec.out_dir)
    skipped: list[dict] = []
    rows: list[dict] = []
    for item in spec.inputs:
        try:
            rows.extend(build_rows_for_input(item, spec.config, spec.imagery, skipped, spec.strict, spec.sd))
        except SmartDataError as exc:
            if spec.strict:
                raise
            skipped.append({"input": str(item.folder), "frame_id": None, "reason": str(exc)})
    rows.sort(key=lambda r: r["frame_id"])
    shard_rel, info = None, {"rows": 0, "bytes": 0, "sha256": None}
    if rows:
        shard_rel = f"shards/part-{spec.task_id:05d}.parquet"
        info = write_shard(out / shard_rel, rows, spec.config.row_group_rows)
    record = TaskRecord(spec.task_id, shard_rel, info["rows"], info["bytes"], info["sha256"],
                        sum(1 for s in skipped if s["frame_id"]), skipped,
                        round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1))
    atomic_write_json(out / "_progress" / f"task-{spec.task_id:05d}.json", record.to_json())
    return record.to_json()
