"""Per-city SD extracts, clipped once before the tasks from the OSM file serving each city.

For every city with frames: the serving file (``sd/city_sources.py``), the union of the city's frame
footprints as cells (``sd/footprint_cells.py``, reach = footprint radius + margin + segment reach), and the
clipped extract ``<cache>/sd_clips/<city>-<key>.osm.pbf`` where key = sha256(source sha256, cells, highway
filter, margin, clip version). An extract already in the cache is reused; workers load only the extract
of their frames' city. ``per-input``, ``derived`` and ``overpass`` sources need no extracts.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..geometry.region import DEFAULT_REGION
from ..sd.attributes import highway_filter
from ..sd.city_sources import resolve_city_sources
from ..sd.clip import CLIP_VERSION, ClipReport, clip_osm_file
from ..sd.footprint_cells import SEGMENT_REACH_M, FootprintCells
from ..sd.source import is_overpass
from ..shards.writer import file_sha256
from .pipeline_config import DERIVED, PER_INPUT, PipelineConfig


@dataclass(frozen=True)
class SDPlan:
    """What each task's workers read: the clipped extract per city, or why a city has none."""

    path_by_city: dict[str, str] = field(default_factory=dict)
    reason_by_city: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class ExtractJob:
    city: str
    source: str
    out: str
    cached: bool
    cells: int
    area_km2: float


def uses_extracts(cfg: PipelineConfig) -> bool:
    return cfg.sd.source not in (PER_INPUT, DERIVED) and not is_overpass(cfg.sd.source)


def extract_jobs(
    cfg: PipelineConfig, points_by_city: dict[str, tuple[np.ndarray, np.ndarray]]
) -> tuple[list[ExtractJob], dict[str, str]]:
    """The extract of each city (cached or to clip) and the reasons of cities without a source."""
    sources = resolve_city_sources(
        cfg.sd.source, cfg.sd.source_by_city(), points_by_city, cfg.source_file or "the pipeline"
    )
    reach_m = DEFAULT_REGION.footprint_radius_m + cfg.sd.margin_m + SEGMENT_REACH_M
    digests: dict[str, str] = {}
    jobs, reasons = [], {}
    for city, cs in sorted(sources.items()):
        if cs.path is None:
            reasons[city] = cs.reason
            continue
        if cs.path not in digests:
            digests[cs.path] = file_sha256(cs.path)
        cells = FootprintCells.from_points(*points_by_city[city], reach_m)
        key = hashlib.sha256(
            f"{digests[cs.path]}|{cells.digest()}|{cfg.sd.highways}|{cfg.sd.margin_m}|clip-v{CLIP_VERSION}".encode()
        ).hexdigest()[:16]
        out = Path(cfg.cache_root) / "sd_clips" / f"{city}-{key}.osm.pbf"
        jobs.append(ExtractJob(city, cs.path, str(out), out.is_file(), len(cells), cells.area_km2()))
    return jobs, reasons


def prepare_extracts(
    cfg: PipelineConfig,
    points_by_city: dict[str, tuple[np.ndarray, np.ndarray]],
    on_clip: Callable[[ExtractJob], object] | None = None,
) -> tuple[SDPlan, list[ClipReport]]:
    """Clip what is not cached yet (one streaming pass set per city), return the plan for the tasks."""
    jobs, reasons = extract_jobs(cfg, points_by_city)
    reports = []
    reach_m = DEFAULT_REGION.footprint_radius_m + cfg.sd.margin_m + SEGMENT_REACH_M
    for job in jobs:
        if not job.cached:
            if on_clip:
                on_clip(job)
            cells = FootprintCells.from_points(*points_by_city[job.city], reach_m)
            reports.append(clip_osm_file(job.source, cells, highway_filter(cfg.sd.highways), job.out))
    return SDPlan({j.city: j.out for j in jobs}, reasons), reports
