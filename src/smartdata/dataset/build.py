"""``smart dataset build``: plan → imagery / prefetch → tasks → manifest.

* Plan: find the inputs under every root, sort them, cut them into tasks of ``inputs_per_task``.
* Imagery: ``simulated`` renders the project's own imagery per city (cached under
  ``cache/sim_imagery/<city>-<hash>``); a network source prefetches the unique tile set of all frames,
  concurrently and politely, before any task runs.
* Tasks: each writes one shard atomically and then a record in ``_progress/``; a rerun of the same command
  skips recorded tasks, so a killed build resumes and ends with the same rows.
* Manifest: schema version, pipeline, sources and versions, counts, every shard (rows, bytes, sha256),
  skipped inputs and frames with reasons.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from .. import __version__
from ..atomic import atomic_write_json
from ..av2.frames import SamplingConfig, sample_frames
from ..av2.inputs import AV2Input, discover_inputs
from ..errors import ConfigError, SmartDataError
from ..geo.cities import city_from_any
from ..shards.schema import SCHEMA_VERSION
from ..sim import SIMULATED_LABEL
from ..tiles.redact import redact_text
from .executors import EXECUTORS, default_workers
from .pipeline_config import PipelineConfig
from .task import ImageryPlan, TaskSpec

PLAN_FILE = "_progress/plan.json"


@dataclass
class BuildResult:
    out_dir: Path
    manifest: dict
    seconds: float


def _input_city(item: AV2Input) -> str:
    if item.kind == "scenario":
        import pyarrow.parquet as pq

        try:
            city = pq.read_table(item.data_path, columns=["city"]).column("city")[0].as_py()
        except Exception as exc:  # a corrupt file is reported by its task
            raise SmartDataError(f"{item.data_path}: {exc}") from None
        return city_from_any(city).code
    import re

    m = re.search(r"____([A-Z]{3})_city_", item.map_path.name)
    return m.group(1) if m else "UNKNOWN"


def _sim_imagery(cfg: PipelineConfig, inputs: list[AV2Input], console: Console) -> ImageryPlan:
    from ..sim.imagery import render_imagery_for_maps

    by_city: dict[str, list[Path]] = {}
    for item in inputs:
        try:
            by_city.setdefault(_input_city(item), []).append(item.map_path)
        except SmartDataError:
            continue
    specs, labels = {}, {}
    for city, maps in sorted(by_city.items()):
        if city == "UNKNOWN":
            continue
        h = hashlib.sha256()
        for m in sorted(maps):
            h.update(hashlib.sha256(Path(m).read_bytes()).digest())
        h.update(f"seed={cfg.imagery.seed};zoom={cfg.imagery.zoom};renderer=1".encode())
        name = f"{city}-{h.hexdigest()[:12]}"
        folder = Path(cfg.cache_root) / "sim_imagery" / name
        if not (folder / "imagery.json").is_file():
            console.print(f"rendering simulated imagery for {city} ({len(maps)} maps) → {folder}")
            tmp = folder.with_name(f".tmp-{name}")
            shutil.rmtree(tmp, ignore_errors=True)
            render_imagery_for_maps(sorted(maps), city, tmp, cfg.imagery.seed, cfg.imagery.zoom)
            shutil.rmtree(folder, ignore_errors=True)
            tmp.rename(folder)
        specs[city] = str(folder)
        labels[city] = f"{SIMULATED_LABEL}:smart-sim-imagery:{name}"
    return ImageryPlan(specs, labels, simulated=True)


def _plan_frames(cfg: PipelineConfig, inputs: list[AV2Input]) -> list:
    """Every sampled frame of every readable input (unreadable ones are reported by their tasks)."""
    frames = []
    for item in inputs:
        try:
            frames.extend(sample_frames(item, SamplingConfig(cfg.rate_hz, cfg.drop_still_m)))
        except SmartDataError:
            continue
    return frames


def _network_imagery(cfg: PipelineConfig, frames: list, console: Console) -> ImageryPlan:
    from ..raster.bev_grid import BEVGrid
    from ..raster.satellite_crop import SatelliteCropper
    from ..tiles.provider import open_tile_provider

    im = cfg.imagery
    from ..retry_policy import RetryPolicy

    policy = RetryPolicy(max_attempts=im.max_attempts, base_delay_s=im.retry_base_delay_s)
    provider = open_tile_provider(im.source, cfg.cache_root, im.cache_only, im.workers, im.rate_limit_rps, policy=policy, timeout_s=im.timeout_s)
    if provider.fetcher is not None:
        cropper = SatelliteCropper(provider, im.zoom, BEVGrid(im.res_m_per_px))
        tiles = {t for f in frames for t in cropper.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad)}
        console.print(f"prefetching {len(tiles)} unique tiles for {len(frames)} frames ({provider.label})")
        with Progress(TextColumn("tiles"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
            t = bar.add_task("tiles", total=len(tiles))
            report = provider.prefetch(tiles, on_done=lambda n: bar.advance(t, n))
        if report is not None and report.failed:
            console.print(f"[yellow]{len(report.failed)} tiles could not be fetched; their frames will be skipped[/yellow]")
    simulated = _is_simulated_tiles(im.source)
    label = f"{SIMULATED_LABEL}:{provider.label}" if simulated else provider.label
    return ImageryPlan({}, {}, simulated=simulated, default_spec=im.source, default_label=label)


def _is_simulated_tiles(spec: str) -> bool:
    """Tiles rendered by this project: a folder with imagery.json, or inside a simulated world."""
    from ..geo.sim_world import find_world_file

    p = Path(spec)
    if not p.exists():
        return False
    for meta in (p / "imagery.json", p.with_suffix(".json")):
        if meta.is_file():
            try:
                return bool(json.loads(meta.read_text()).get("simulated"))
            except ValueError:
                return False
    world = find_world_file(p.parent if p.is_file() else p)
    if world is not None:
        try:
            return bool(json.loads(world.read_text()).get("simulated"))
        except ValueError:
            return False
    return False


def _prefetch_overpass(cfg: PipelineConfig, frames: list) -> None:
    import numpy as np

    from ..sd.source import load_roads_for_points

    lat = np.array([f.lat_deg for f in frames])
    lon = np.array([f.lon_deg for f in frames])
    load_roads_for_points(cfg.sd.source, lat, lon, cfg.sd.margin_m, Path(cfg.cache_root) / "overpass", cfg.sd.cache_only)


def _prepare_out_dir(out: Path, cfg: PipelineConfig, overwrite: bool) -> dict | None:
    """Returns the existing plan when resuming; refuses to touch a finished or foreign dataset."""
    plan_path = out / PLAN_FILE
    if out.exists() and any(out.iterdir()):
        ours = (out / "manifest.json").exists() or plan_path.exists()
        if overwrite:
            if not ours:
                raise ConfigError(f"{out} is not empty and is not a smart dataset; refusing to delete it, pick another --out")
            shutil.rmtree(out)
        elif (out / "manifest.json").exists():
            raise ConfigError(f"{out} already holds a finished dataset; pass --overwrite to rebuild it")
        elif plan_path.exists():
            plan = json.loads(plan_path.read_text())
            if plan.get("fingerprint") != cfg.fingerprint():
                raise ConfigError(f"{out} holds an unfinished build of a different pipeline; pass --overwrite to start over")
            return plan
        else:
            raise ConfigError(f"{out} is not empty and is not a smart dataset; pick another --out")
    out.mkdir(parents=True, exist_ok=True)
    return None


def _versions() -> dict:
    out = {"smart": __version__}
    for pkg in ("pyarrow", "osmium", "pyproj", "shapely", "opencv-python-headless", "numpy", "mercantile"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def build_dataset(cfg: PipelineConfig, out: str | Path, workers: int | None = None, executor: str = "local",
                  overwrite: bool = False, strict: bool = False, console: Console | None = None) -> BuildResult:
    console = console or Console(stderr=True)
    t0 = time.perf_counter()
    out = Path(out)
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}: use local or ray")
    _prepare_out_dir(out, cfg, overwrite)
    inputs: list[AV2Input] = []
    root_errors: list[dict] = []
    for root in cfg.roots:
        folder_errors: list = []
        try:
            inputs.extend(discover_inputs(root, None if strict else folder_errors))
        except SmartDataError as exc:
            if strict:
                raise
            root_errors.append({"input": root, "frame_id": None, "reason": str(exc)})
        root_errors.extend({"input": str(f), "frame_id": None, "reason": msg} for f, msg in folder_errors)
    inputs.sort(key=lambda i: str(i.folder))
    needs_plan = cfg.imagery.source != "simulated" or cfg.sd.source.startswith("overpass")
    frames = _plan_frames(cfg, inputs) if needs_plan else []
    if cfg.imagery.source == "simulated":
        imagery = _sim_imagery(cfg, inputs, console)
    else:
        imagery = _network_imagery(cfg, frames, console)
    if cfg.sd.source.startswith("overpass"):
        _prefetch_overpass(cfg, frames)
    n = cfg.inputs_per_task
    specs = [TaskSpec(k, tuple(inputs[i : i + n]), cfg, imagery, str(out), strict) for k, i in enumerate(range(0, len(inputs), n))]
    atomic_write_json(out / PLAN_FILE, {"fingerprint": cfg.fingerprint(), "tasks": len(specs), "inputs": [str(i.folder) for i in inputs]})
    done = {int(p.stem.split("-")[1]) for p in (out / "_progress").glob("task-*.json")}
    todo = [s for s in specs if s.task_id not in done or not _record_ok(out, s.task_id)]
    workers = workers if workers else (cfg.workers or default_workers())
    if done:
        console.print(f"resuming: {len(specs) - len(todo)} of {len(specs)} tasks already done")
    columns = (TextColumn("[bold]building[/bold]"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rows]} rows"),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("tasks", total=len(specs), completed=len(specs) - len(todo), rows=0, rate="")
        counter = {"rows": 0, "t": time.perf_counter()}

        def on_done(record: dict) -> None:
            counter["rows"] += record["rows"]
            dt = max(time.perf_counter() - counter["t"], 1e-9)
            bar.update(task, advance=1, rows=counter["rows"], rate=f"{counter['rows'] / dt:.1f} frames/s")

        EXECUTORS[executor](todo, workers, on_done)
    manifest = _write_manifest(out, cfg, specs, inputs, imagery, root_errors, time.perf_counter() - t0, workers, executor)
    return BuildResult(out, manifest, time.perf_counter() - t0)


def _record_ok(out: Path, task_id: int) -> bool:
    try:
        rec = json.loads((out / "_progress" / f"task-{task_id:05d}.json").read_text())
    except (OSError, ValueError):
        return False
    return rec["shard"] is None or (out / rec["shard"]).is_file()


def _write_manifest(out: Path, cfg: PipelineConfig, specs, inputs, imagery: ImageryPlan, root_errors, seconds: float, workers: int, executor: str) -> dict:
    records = [json.loads((out / "_progress" / f"task-{s.task_id:05d}.json").read_text()) for s in specs]
    shards = [{"path": r["shard"], "rows": r["rows"], "bytes": r["bytes"], "sha256": r["sha256"]} for r in records if r["shard"]]
    skipped = root_errors + [s for r in records for s in r["skipped"]]
    inputs_skipped = sum(1 for s in skipped if s["frame_id"] is None)
    frames = sum(r["rows"] for r in records)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "name": cfg.name,
        "pipeline": json.loads(redact_text(json.dumps(cfg.to_json()))),
        "pipeline_fingerprint": cfg.fingerprint(),
        "sources": {
            "sd": {"source": redact_text(cfg.sd.source), "highways": cfg.sd.highways, "margin_m": cfg.sd.margin_m, "licence": "ODbL 1.0, © OpenStreetMap contributors"},
            "imagery": {
                "simulated": imagery.simulated,
                "labels": sorted(set(imagery.label_by_city.values()) | ({imagery.default_label} if imagery.default_label else set())),
                "zoom": cfg.imagery.zoom,
                "res_m_per_px": cfg.imagery.res_m_per_px,
            },
            "hd_maps": {"source": "Argoverse 2", "licence": "CC BY-NC-SA 4.0, © 2022 Argo AI, LLC"},
        },
        "versions": _versions(),
        "counts": {
            "inputs": len(inputs),
            "inputs_skipped": inputs_skipped,
            "frames": frames,
            "frames_skipped": sum(1 for s in skipped if s["frame_id"]),
            "shards": len(shards),
            "bytes": sum(s["bytes"] for s in shards),
        },
        "shards": shards,
        "skipped": skipped,
        "build": {"seconds": round(seconds, 2), "workers": workers, "executor": executor, "frames_per_s": round(frames / max(seconds, 1e-9), 2)},
    }
    atomic_write_json(out / "manifest.json", manifest)
    return manifest
