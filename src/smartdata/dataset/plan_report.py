"""``smart dataset plan``: what a build will do before it does it (also printed by a build that downloads).

Frames per city, unique tiles (to fetch vs already in the cache), the download time at the configured
rate limit (a lower bound on the time: the fetcher never exceeds ``rate_limit_rps``), the disk the tiles
take (at ``TILE_BYTES_ESTIMATE`` per tile, measured on Mapbox satellite jpg90 256-px tiles of urban areas,
about 15–30 KB) and the SD extracts to clip (or found in the cache).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rich.console import Console
from rich.table import Table

from ..tiles.cache import TileCache
from ..tiles.provider import tile_layout
from .pipeline_config import PipelineConfig
from .plan import FramePlan
from .sd_extracts import ExtractJob, extract_jobs, uses_extracts

TILE_BYTES_ESTIMATE = 25_000


@dataclass
class PlanReport:
    inputs: int
    frames: int
    frames_by_city: dict[str, int]
    tiles_total: int = 0
    tiles_cached: int = 0
    network: bool = False
    rate_limit_rps: float = 0.0
    max_tiles: int = 0
    extracts: list[ExtractJob] = field(default_factory=list)
    sd_missing: dict[str, str] = field(default_factory=dict)
    plan_seconds: float = 0.0

    @property
    def tiles_to_fetch(self) -> int:
        return self.tiles_total - self.tiles_cached if self.network else 0

    @property
    def download_s(self) -> float:
        return self.tiles_to_fetch / self.rate_limit_rps if self.rate_limit_rps > 0 else 0.0

    @property
    def over_max_tiles(self) -> bool:
        return self.max_tiles > 0 and self.tiles_to_fetch > self.max_tiles

    def to_json(self) -> dict:
        return {
            "inputs": self.inputs,
            "frames": self.frames,
            "frames_by_city": self.frames_by_city,
            "tiles_total": self.tiles_total,
            "tiles_cached": self.tiles_cached,
            "tiles_to_fetch": self.tiles_to_fetch,
            "download_s": round(self.download_s, 1),
            "download_bytes_estimate": self.tiles_to_fetch * TILE_BYTES_ESTIMATE,
            "max_tiles": self.max_tiles,
            "over_max_tiles": self.over_max_tiles,
            "sd_extracts": [
                {
                    "city": j.city,
                    "source": j.source,
                    "extract": j.out,
                    "cached": j.cached,
                    "cells": j.cells,
                    "area_km2": round(j.area_km2, 1),
                }
                for j in self.extracts
            ],
            "sd_missing": self.sd_missing,
            "plan_seconds": round(self.plan_seconds, 2),
        }


def make_plan_report(cfg: PipelineConfig, n_inputs: int, plan: FramePlan) -> PlanReport:
    report = PlanReport(
        n_inputs,
        plan.frames,
        dict(plan.frames_by_city),
        plan_seconds=plan.seconds,
        rate_limit_rps=cfg.imagery.rate_limit_rps,
        max_tiles=cfg.imagery.max_tiles,
    )
    if cfg.imagery.source != "simulated":
        layout = tile_layout(cfg.imagery.source)
        report.network = layout.network
        report.tiles_total = len(plan.tiles)
        if layout.network:
            cache = TileCache(cfg.cache_root, layout.name, layout.ext)
            report.tiles_cached = sum(1 for t in plan.tiles if cache.has(t))
        else:
            report.tiles_cached = report.tiles_total
    if uses_extracts(cfg) and plan.points_by_city:
        report.extracts, report.sd_missing = extract_jobs(cfg, plan.points_by_city)
    return report


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def print_plan(report: PlanReport, console: Console) -> None:
    t = Table(title="build plan")
    t.add_column("item")
    t.add_column("value", justify="right")
    t.add_row("inputs", str(report.inputs))
    t.add_row("frames", str(report.frames))
    for city, n in sorted(report.frames_by_city.items()):
        t.add_row(f"frames in {city}", str(n))
    if report.tiles_total:
        t.add_row("unique tiles", str(report.tiles_total))
        t.add_row("tiles already cached", str(report.tiles_cached))
        t.add_row("tiles to fetch", str(report.tiles_to_fetch))
    if report.tiles_to_fetch:
        t.add_row("download time", f"≥ {_duration(report.download_s)} at {report.rate_limit_rps:g} tiles/s")
        t.add_row("tile disk (estimate)", f"{report.tiles_to_fetch * TILE_BYTES_ESTIMATE / 1e9:.2f} GB")
        if report.max_tiles:
            t.add_row("max_tiles", str(report.max_tiles) + ("  [red]exceeded[/red]" if report.over_max_tiles else ""))
    for j in report.extracts:
        state = "cached" if j.cached else "to clip"
        t.add_row(f"SD extract {j.city}", f"{state}: {j.cells} cells ≈ {j.area_km2:.0f} km² from {j.source}")
    for city, reason in sorted(report.sd_missing.items()):
        t.add_row(f"SD extract {city}", f"[yellow]none[/yellow]: {reason}")
    t.add_row("planning", f"{report.plan_seconds:.1f} s")
    console.print(t)
