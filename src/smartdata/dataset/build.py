"""``smart dataset build``: plan → imagery / prefetch / SD extracts → tasks → manifest.

* Tasks: find the inputs under every root (AV2 folders and HD-map files, ``inputs.py``), sort them, cut them
  into tasks of ``inputs_per_task``. Tasks of an earlier build of the same pipeline keep their inputs and ids;
  inputs added since form new tasks. Settings that do not suit the inputs found stop the build first
  (``check_inputs_fit``).
* Plan (in the worker pool, ``plan.py``): every frame's pose, its city and the tiles its crop reads.
* Imagery: ``simulated`` renders the project's own imagery per city (cached under
  ``cache/sim_imagery/<city>-<hash>``), and per HD map around its planned frames
  (``cache/sim_imagery/hdmap-<sha8>-<hash>``, ``hdmap/sim_imagery.py``); a network source prints the plan
  (``plan_report.py``), refuses to start when it would fetch more than ``[imagery] max_tiles``, then
  prefetches the unique tile set of all frames, concurrently and politely, before any task runs. Georeferenced
  images (``smartdata/orthophoto``) have no tiles: they are opened once here and cut by the workers.
* SD: per-city sources (a file, a folder, an ``[sd.sources]`` table) are clipped once per city to the
  city's footprints (``sd_extracts.py``); workers load only their city's small extract.
* Tasks: each writes one shard atomically and then a record in ``_progress/``; a rerun of the same command
  skips recorded tasks, so a killed build resumes and ends with the same rows. A rerun on a finished
  dataset of the same pipeline and inputs says "up to date" and changes nothing.
* Manifest: schema version, pipeline, sources and versions (each HD map with its format, sha256 and the
  licence note of its folder), counts, every shard (rows, bytes, sha256), skipped inputs and frames with
  reasons; rewritten atomically after every build (appends included). The skipped inputs and frames also go
  to ``skipped.jsonl`` (one JSON object a line), which a failed build's short summary names.
* Before any work (``preflight.py``): missing or unreadable roots and OSM files, roots without inputs.
* Faults: one build per output folder (``.smart-build.lock``, ``folder_lock.py``; temporaries of killed builds
  are removed under it). Shared caches are safe under concurrent builds on several processes or machines:
  files are written atomically, simulated imagery is rendered into a temporary folder that is renamed into
  place (``atomic.publish_folder``; one renderer per folder where the filesystem has locks).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.text import Text

from .. import __version__, ctrl_c_latch
from ..atomic import publish_folder, remove_stale_temps, temp_tag
from ..errors import ConfigError, SmartDataError, StorageError
from ..hdmap.licence import licence_note
from ..shards.schema import SCHEMA_VERSION
from ..sim import SIMULATED_LABEL
from ..storage.location import Location, as_location, local_copy
from ..storage.object_lock import lock_for
from ..storage.object_path import ObjectPath
from ..storage.object_writes import remove_stale_temps as remove_stale_temps_at
from ..storage.object_writes import remove_tree, write_json
from ..tiles.redact import redact_text
from .build_registration import register_at_build
from .executors import EXECUTORS, default_workers
from .inputs import BuildInput, HDMapInput, discover_build_inputs, input_key
from .pipeline_config import DERIVED, PER_INPUT, PipelineConfig
from .plan import FramePlan, PlanRequest, plan_frames
from .plan_report import PlanReport, make_plan_report, print_plan
from .preflight import check_before_work, check_found_inputs
from .sd_extracts import SDPlan, prepare_extracts, uses_extracts
from .skip_summary import summary_lines, write_skipped_file
from .task import ImageryPlan, TaskSpec

if TYPE_CHECKING:  # numpy is imported where it is used
    import numpy as np

PLAN_FILE = "_progress/plan.json"
OURS = (  # --overwrite deletes
    "shards",
    "_progress",
    "manifest.json",
    "preview.png",
    "splits.json",
    "skipped.jsonl",
    "registration.json",
)
BUILD_LOCK = ".smart-build.lock"
SKIPPED_FILE = "skipped.jsonl"
AV2_LICENCE = "CC BY-NC-SA 4.0, © 2022 Argo AI, LLC"
HDMAP_RENDERER_VERSION = 1
MAX_SKIP_LINES = 10  # skipped inputs listed one a line; more are summarised by kind


@dataclass
class BuildResult:
    out_dir: Location
    manifest: dict
    seconds: float
    up_to_date: bool = False
    new_tasks: int = 0


def discover_all(cfg: PipelineConfig, strict: bool) -> tuple[list[BuildInput], list[dict]]:
    """Every input under the roots, sorted by key (folder or map file), and the folders that could not be read."""
    inputs: list[BuildInput] = []
    root_errors: list[dict] = []
    for root in cfg.roots:
        folder_errors: list = []
        try:
            inputs.extend(discover_build_inputs(root, None if strict else folder_errors))
        except SmartDataError as exc:
            if strict:
                raise
            root_errors.append({"input": root, "frame_id": None, "reason": str(exc)})
        root_errors.extend({"input": str(f), "frame_id": None, "reason": msg} for f, msg in folder_errors)
    unique = {input_key(i): i for i in inputs}  # a map listed itself and inside a listed folder counts once
    return [unique[k] for k in sorted(unique)], root_errors


def check_inputs_fit(cfg: PipelineConfig, inputs: list[BuildInput]) -> None:
    """Settings that need HD maps (``drive``, ``derived``) or AV2 folders (``per-input``) against the inputs found."""
    maps = sum(1 for i in inputs if isinstance(i, HDMapInput))
    av2 = len(inputs) - maps
    where = cfg.source_file or "the pipeline"
    if cfg.drive is not None and maps == 0 and av2:
        raise ConfigError(
            f"{where}: [sampling] drive synthesises frames for HD-map inputs, and [inputs] roots hold "
            f"none ({av2} AV2 inputs keep their own logs); remove drive or add an HD map"
        )
    if cfg.sd.source == DERIVED and av2:
        raise ConfigError(
            f'{where}: [sd] source = "derived" makes SD roads from HD-map inputs only, and [inputs] '
            f"roots hold {av2} AV2 inputs; give them an OSM source or build them separately"
        )
    if cfg.sd.source == PER_INPUT and maps:
        raise ConfigError(
            f'{where}: [sd] source = "per-input" reads the OSM file of each AV2 folder, and [inputs] '
            f'roots hold {maps} HD map(s); set [sd] source to an OSM file or folder, "overpass" '
            'or (offline tests) "derived"'
        )


def plan_request(cfg: PipelineConfig) -> PlanRequest:
    from ..tiles.provider import tile_layout

    size = tile_layout(cfg.imagery.source).tile_size_px if cfg.imagery.source != "simulated" else 0
    return PlanRequest(cfg.rate_hz, cfg.drop_still_m, size, cfg.imagery.zoom, cfg.imagery.res_m_per_px, cfg.drive)


def run_plan(cfg: PipelineConfig, inputs: list[BuildInput], workers: int, console: Console) -> FramePlan:
    columns = (
        TextColumn("[bold]planning[/bold]"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=True) as bar:
        t = bar.add_task("inputs", total=len(inputs))
        return plan_frames(inputs, plan_request(cfg), workers, on_chunk=lambda n: bar.advance(t, n))


def _sim_imagery(cfg: PipelineConfig, inputs: Sequence[BuildInput], plan: FramePlan, console: Console) -> ImageryPlan:
    from ..sim.imagery import render_imagery_for_maps

    by_city: dict[str, list[Location]] = {}  # map files, on disk or in an object store
    for item in inputs:
        if isinstance(item, HDMapInput):
            continue
        city = plan.city_by_input.get(input_key(item))
        if city is not None:
            by_city.setdefault(city, []).append(item.map_path)
    specs, labels = {}, {}
    for city, city_maps in sorted(by_city.items()):
        ordered = sorted(city_maps, key=lambda m: m.parts)  # as sorted() orders local paths
        h = hashlib.sha256()
        for m in ordered:
            h.update(hashlib.sha256(m.read_bytes()).digest())
        h.update(f"seed={cfg.imagery.seed};zoom={cfg.imagery.zoom};renderer=1".encode())
        name = f"{city}-{h.hexdigest()[:12]}"
        folder = Path(cfg.cache_root) / "sim_imagery" / name

        maps = [local_copy(m, cfg.cache_root) for m in ordered]  # (objects: read once into the cache)

        def render(tmp: Path, maps: list[Path] = maps, city: str = city) -> dict:
            return render_imagery_for_maps(maps, city, tmp, cfg.imagery.seed, cfg.imagery.zoom)

        render_once(
            folder,
            render,
            lambda: console.print(f"rendering simulated imagery for {city} ({len(maps)} maps) → {folder}"),
        )
        specs[city] = str(folder)
        labels[city] = f"{SIMULATED_LABEL}:smart-sim-imagery:{name}"
    map_specs, map_labels = {}, {}
    for item in inputs:
        if not isinstance(item, HDMapInput):
            continue
        xy = plan.local_xy_by_map.get(input_key(item))
        if xy is not None:
            folder = _hd_map_imagery(cfg, item, xy, console)
            map_specs[input_key(item)] = str(folder)
            map_labels[input_key(item)] = f"{SIMULATED_LABEL}:smart-sim-imagery:{folder.name}"
    return ImageryPlan(specs, labels, simulated=True, spec_by_input=map_specs, label_by_input=map_labels)


def _hd_map_imagery(cfg: PipelineConfig, item: HDMapInput, frames_xy_m: np.ndarray, console: Console) -> Path:
    """Tiles rendered from one HD map around its planned frames, cached by (map bytes, frames, seed, zoom)."""
    from ..hdmap.detect import read_hd_map
    from ..hdmap.sim_imagery import render_lane_map_imagery

    map_sha = hashlib.sha256(item.path.read_bytes()).hexdigest()
    h = hashlib.sha256(map_sha.encode())
    h.update(frames_xy_m.round(3).tobytes())
    h.update(f"seed={cfg.imagery.seed};zoom={cfg.imagery.zoom};renderer={HDMAP_RENDERER_VERSION}".encode())
    name = f"hdmap-{map_sha[:8]}-{h.hexdigest()[:12]}"
    folder = Path(cfg.cache_root) / "sim_imagery" / name
    render_once(
        folder,
        lambda tmp: render_lane_map_imagery(
            read_hd_map(item.path), frames_xy_m, tmp, cfg.imagery.seed, cfg.imagery.zoom
        ),
        lambda: console.print(
            f"rendering simulated imagery for {item.path.name} ({len(frames_xy_m)} frames) → {folder}"
        ),
    )
    return folder


def render_once(folder: Path, render: Callable[[Path], object], announce: Callable[[], object]) -> None:
    """``folder`` of the shared cache (``imagery.json`` marks it complete), rendered by ``render(tmp)`` unless a
    build, here or on another machine, has published it already. Renderers of one folder take turns on a lock
    beside it (where the filesystem has locks; without them both render and the first rename wins)."""
    if (folder / "imagery.json").is_file():
        return
    folder.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(folder.parent)
    fd = os.open(folder.parent / f".{folder.name}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)  # waits while another build renders this folder
        except OSError:
            pass  # no locks here: publish_folder alone keeps readers safe
        if (folder / "imagery.json").is_file():
            return
        if folder.exists():  # an incomplete folder (of an older version of this code): set aside, then removed
            aside = folder.with_name(f".tmp-{folder.name}.{temp_tag()}.stale")
            try:
                os.rename(folder, aside)
            except OSError:
                pass
            shutil.rmtree(aside, ignore_errors=True)
        announce()
        publish_folder(folder, render)
    finally:
        os.close(fd)


def _network_imagery(cfg: PipelineConfig, plan: FramePlan, report: PlanReport, console: Console) -> ImageryPlan:
    from ..orthophoto.mosaic import is_orthophoto_source, open_orthophoto
    from ..retry_policy import RetryPolicy
    from ..tiles.http_fetcher import FAIL_FAST_AFTER
    from ..tiles.provider import open_tile_provider

    im = cfg.imagery
    if is_orthophoto_source(im.source):  # georeferenced images: opened here so a bad world file stops the build
        mosaic = open_orthophoto(im.source)
        console.print(f"imagery: {mosaic.label}, cut directly from the images (no tiles to fetch)")
        return ImageryPlan({}, {}, simulated=False, default_spec=im.source, default_label=mosaic.label)
    policy = RetryPolicy(max_attempts=im.max_attempts, base_delay_s=im.retry_base_delay_s)
    provider = open_tile_provider(
        im.source, cfg.cache_root, im.cache_only, im.workers, im.rate_limit_rps, policy=policy, timeout_s=im.timeout_s
    )
    fetch = None
    if provider.fetcher is not None:
        if report.over_max_tiles:
            raise ConfigError(
                f"this build would download {report.tiles_to_fetch} tiles, more than [imagery] max_tiles = "
                f"{im.max_tiles} in {cfg.source_file or 'the pipeline'}; no tile was requested. "
                "Raise max_tiles (0 = no limit) or build fewer inputs"
            )
        console.print(
            f"prefetching {report.tiles_to_fetch} of {len(plan.tiles)} unique tiles for {plan.frames} frames "
            f"({provider.label})"
        )
        columns = (
            TextColumn("tiles"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
        )
        with Progress(*columns, console=console, transient=False) as bar:
            t = bar.add_task("tiles", total=report.tiles_to_fetch, rate="")
            t0 = time.perf_counter()
            done = {"n": 0}

            def advance(n: int) -> None:
                done["n"] += n
                bar.update(t, advance=n, rate=f"{done['n'] / max(time.perf_counter() - t0, 1e-9):.1f} tiles/s")

            fetch = provider.prefetch(plan.tiles, on_done=advance, fail_fast_after=FAIL_FAST_AFTER)
        if fetch is not None and fetch.failed:
            console.print(
                f"[yellow]{len(fetch.failed)} tiles could not be fetched; their frames will be skipped[/yellow]"
            )
    simulated = _is_simulated_tiles(im.source)
    label = f"{SIMULATED_LABEL}:{provider.label}" if simulated else provider.label
    failures = {}
    if fetch is not None:
        failures = {
            f"{t.z}/{t.x}/{t.y}": f"tile {t.z}/{t.x}/{t.y}: the server answered HTTP 404 (no such tile)"
            for t in fetch.missing
        }
        failures.update({f"{t.z}/{t.x}/{t.y}": f"tile {t.z}/{t.x}/{t.y}: {msg}" for t, msg in fetch.failed})
    return ImageryPlan({}, {}, simulated=simulated, default_spec=im.source, default_label=label, tile_failures=failures)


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


def _prefetch_overpass(cfg: PipelineConfig, plan: FramePlan) -> None:
    import numpy as np

    from ..sd.source import load_roads_for_points

    pts = list(plan.points_by_city.values())
    lat = np.concatenate([p[0] for p in pts]) if pts else np.zeros(0)
    lon = np.concatenate([p[1] for p in pts]) if pts else np.zeros(0)
    load_roads_for_points(
        cfg.sd.source, lat, lon, cfg.sd.margin_m, Path(cfg.cache_root) / "overpass", cfg.sd.cache_only
    )


def _remove_ours(out: Location) -> None:
    """``--overwrite``: delete only what a build wrote, never a user's other files in the folder."""
    for name in OURS:
        remove_tree(out / name)


def _prepare_out_dir(out: Location, cfg: PipelineConfig, overwrite: bool) -> dict | None:
    """The plan of an earlier build of the same pipeline here (finished or not), or None for a fresh start.

    Refuses a folder that holds another pipeline's dataset (unless ``overwrite``) or files that are not a
    smart dataset's.
    """
    plan_path = out / PLAN_FILE
    manifest_path = out / "manifest.json"
    if not (out.exists() and any(p.name != BUILD_LOCK for p in out.iterdir())):
        out.mkdir(parents=True, exist_ok=True)
        return None
    ours = manifest_path.exists() or plan_path.exists()
    if not ours:
        what = "refusing to delete it" if overwrite else "pick another --out"
        raise ConfigError(f"{out} is not empty and is not a smart dataset; {what}, pick another --out")
    if overwrite:
        _remove_ours(out)
        return None
    fingerprint = None
    plan = None
    if plan_path.exists():
        plan = json.loads(plan_path.read_text())
        fingerprint = plan.get("fingerprint")
    elif manifest_path.exists():
        fingerprint = json.loads(manifest_path.read_text()).get("pipeline_fingerprint")
    if fingerprint not in cfg.accepted_fingerprints():
        state = "a finished dataset" if manifest_path.exists() else "an unfinished build"
        raise ConfigError(
            f"{out} holds {state} of a different pipeline; pass --overwrite to rebuild it, or pick another --out"
        )
    return plan or {"fingerprint": fingerprint, "tasks": []}


def _assign_tasks(previous: dict | None, inputs: list[BuildInput], per_task: int) -> tuple[list[list[str]], int]:
    """Earlier tasks keep their inputs and ids; inputs not in any of them form new tasks. Returns (tasks, new)."""
    folders = [input_key(i) for i in inputs]
    old: list[list[str]] = []
    if previous:
        tasks = previous.get("tasks", [])
        if isinstance(tasks, int):  # plan files of earlier versions: the count and the sorted inputs
            prev = previous.get("inputs", [])
            tasks = [prev[i : i + per_task] for i in range(0, len(prev), per_task)]
        old = [list(t) for t in tasks]
    known = {f for t in old for f in t}
    removed = sorted(known - set(folders))
    if removed:
        raise ConfigError(
            f"{len(removed)} input(s) of the existing dataset are no longer under [inputs] (first: {removed[0]}); "
            "pass --overwrite to rebuild without them"
        )
    new = [f for f in folders if f not in known]
    fresh = [new[i : i + per_task] for i in range(0, len(new), per_task)]
    return old + fresh, len(fresh)


def _versions() -> dict:
    out = {"smart": __version__}
    for pkg in ("pyarrow", "osmium", "pyproj", "shapely", "opencv-python-headless", "numpy", "mercantile"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def build_dataset(
    cfg: PipelineConfig,
    out: str | Path | ObjectPath,
    workers: int | None = None,
    executor: str = "local",
    overwrite: bool = False,
    strict: bool = False,
    console: Console | None = None,
) -> BuildResult:
    console = console or Console(stderr=True)
    t0 = time.perf_counter()
    where = as_location(out, "--out")
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}: use local or ray")
    if where.exists() and not where.is_dir():
        raise ConfigError(f"--out {where} is a file, not a dataset folder; pick another --out")
    check_before_work(cfg)
    with lock_for(where, BUILD_LOCK, "another dataset build"):
        return _build_locked(cfg, where, workers, executor, overwrite, strict, console, t0)


def _build_locked(
    cfg: PipelineConfig,
    out: Location,
    workers: int | None,
    executor: str,
    overwrite: bool,
    strict: bool,
    console: Console,
    t0: float,
) -> BuildResult:
    previous = _prepare_out_dir(out, cfg, overwrite)
    for sub in (out, out / "shards", out / "_progress"):
        remove_stale_temps_at(sub)  # of a build killed here (kill -9); this build holds the folder's lock
    inputs, root_errors = discover_all(cfg, strict)
    check_found_inputs(cfg, len(inputs), root_errors)
    check_inputs_fit(cfg, inputs)
    task_inputs, n_new = _assign_tasks(previous, inputs, cfg.inputs_per_task)
    manifest_path = out / "manifest.json"
    if manifest_path.exists() and n_new == 0 and all(_record_ok(out, k) for k in range(len(task_inputs))):
        console.print(f"{out}: up to date ({len(task_inputs)} tasks of pipeline {cfg.fingerprint()} already built)")
        return BuildResult(out, json.loads(manifest_path.read_text()), time.perf_counter() - t0, up_to_date=True)
    workers = workers if workers else (cfg.workers or default_workers())
    plan = run_plan(cfg, inputs, workers, console)
    report = make_plan_report(cfg, len(inputs), plan)
    if report.tiles_to_fetch or report.over_max_tiles:
        print_plan(report, console)
    if cfg.imagery.source == "simulated":
        imagery = _sim_imagery(cfg, inputs, plan, console)
    else:
        imagery = _network_imagery(cfg, plan, report, console)
    if cfg.sd.source.startswith("overpass"):
        _prefetch_overpass(cfg, plan)
    sd = SDPlan()
    if uses_extracts(cfg):
        sd, clips = prepare_extracts(
            cfg,
            plan.points_by_city,
            on_clip=lambda j: console.print(
                f"clipping the SD roads of {j.city} ({j.cells} cells ≈ {j.area_km2:.0f} km²) from {j.source}"
            ),
        )
        for c in clips:
            console.print(f"  {c.ways_kept} ways, {c.nodes_written} nodes → {c.out} in {c.seconds:.1f} s")
    imagery = register_at_build(cfg, inputs, plan, imagery, sd, out, console)  # [imagery] register / offsets_m
    by_folder = {input_key(i): i for i in inputs}
    specs = [
        TaskSpec(k, tuple(by_folder[f] for f in fs), cfg, imagery, str(out), strict, sd)
        for k, fs in enumerate(task_inputs)
    ]
    write_json(out / PLAN_FILE, {"fingerprint": cfg.fingerprint(), "tasks": task_inputs})
    todo = [s for s in specs if not _record_ok(out, s.task_id)]
    if len(todo) < len(specs):
        verb = "appending" if manifest_path.exists() else "resuming"
        console.print(f"{verb}: {len(specs) - len(todo)} of {len(specs)} tasks already done")
    columns = (
        TextColumn("[bold]building[/bold]"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rows]} rows"),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("tasks", total=len(specs), completed=len(specs) - len(todo), rows=0, rate="")
        counter = {"rows": 0, "t": time.perf_counter()}

        def on_done(record: dict) -> None:
            counter["rows"] += record["rows"]
            dt = max(time.perf_counter() - counter["t"], 1e-9)
            bar.update(task, advance=1, rows=counter["rows"], rate=f"{counter['rows'] / dt:.1f} frames/s")

        EXECUTORS[executor](todo, workers, on_done)
    ctrl_c_latch.raise_if_received()  # the manifest commits the dataset: never after a Ctrl-C
    manifest = _write_manifest(
        out, cfg, specs, inputs, imagery, root_errors, time.perf_counter() - t0, workers, executor
    )
    write_skipped_file(out / SKIPPED_FILE, manifest["skipped"])
    input_skips = [s for s in manifest["skipped"] if s["frame_id"] is None]
    if len(input_skips) <= MAX_SKIP_LINES:
        for s in input_skips:
            console.print(Text.assemble(("skipped input ", "yellow"), s["reason"]), highlight=False, soft_wrap=True)
    else:
        for line in summary_lines(input_skips, out / SKIPPED_FILE):
            console.print(line, highlight=False, soft_wrap=True, markup=False)
    return BuildResult(out, manifest, time.perf_counter() - t0, new_tasks=len(todo))


def quality_problem(manifest: dict, max_skipped_fraction: float, out: Location | None = None) -> str | None:
    """Why a finished build must count as failed (0 frames, or too many frames skipped): a headline, then the
    skip reasons grouped by kind (count and one example each) and the file that lists every one (≤ 10 lines)."""
    c = manifest["counts"]
    total = c["frames"] + c["frames_skipped"]
    if c["frames"] == 0:
        head = "the build produced 0 frames"
    elif total and c["frames_skipped"] / total > max_skipped_fraction:
        head = (
            f"{c['frames_skipped']} of {total} frames were skipped, more than [output] max_skipped_fraction = "
            f"{max_skipped_fraction:g}"
        )
    else:
        return None
    skipped = manifest["skipped"]
    listed = out / SKIPPED_FILE if out is not None and (out / SKIPPED_FILE).is_file() else None
    return "\n".join([head, *summary_lines(skipped, listed)] if skipped else [head])


def _record_ok(out: Location, task_id: int) -> bool:
    try:
        rec = json.loads((out / "_progress" / f"task-{task_id:05d}.json").read_text())
    except (OSError, ValueError, StorageError):  # no record yet (or a torn one of an older version)
        return False
    return rec.get("task_id") == task_id and (rec["shard"] is None or (out / rec["shard"]).is_file())


def _write_manifest(
    out: Location,
    cfg: PipelineConfig,
    specs: list[TaskSpec],
    inputs: list[BuildInput],
    imagery: ImageryPlan,
    root_errors: list[dict],
    seconds: float,
    workers: int,
    executor: str,
) -> dict:
    records = [json.loads((out / "_progress" / f"task-{s.task_id:05d}.json").read_text()) for s in specs]
    shards = [
        {"path": r["shard"], "rows": r["rows"], "bytes": r["bytes"], "sha256": r["sha256"]}
        for r in records
        if r["shard"]
    ]
    skipped = root_errors + [s for r in records for s in r["skipped"]]
    inputs_skipped = sum(1 for s in skipped if s["frame_id"] is None)
    frames = sum(r["rows"] for r in records)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "name": cfg.name,
        "pipeline": json.loads(redact_text(json.dumps(cfg.to_json()))),
        "pipeline_fingerprint": cfg.fingerprint(),
        "sources": {
            "sd": _sd_section(cfg),
            "imagery": {
                "simulated": imagery.simulated,
                "labels": sorted(
                    set(imagery.label_by_city.values())
                    | set(imagery.label_by_input.values())
                    | ({imagery.default_label} if imagery.default_label else set())
                ),
                "zoom": cfg.imagery.zoom,
                "res_m_per_px": cfg.imagery.res_m_per_px,
            },
            "hd_maps": _hd_maps_section(inputs, records),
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
        "build": {
            "seconds": round(seconds, 2),
            "workers": workers,
            "executor": executor,
            "frames_per_s": round(frames / max(seconds, 1e-9), 2),
            "worker_peak_rss_mb": max((r.get("worker_peak_rss_mb", 0.0) for r in records), default=0.0),
        },
    }
    write_json(out / "manifest.json", manifest)  # last: the dataset's commit point, on disk and in a store
    return manifest


def _sd_section(cfg: PipelineConfig) -> dict:
    derived = cfg.sd.source == DERIVED
    licence = (
        "simulated: degraded from each HD map (the map's licence applies)"
        if derived
        else "ODbL 1.0, © OpenStreetMap contributors"
    )
    out = {
        "source": redact_text(cfg.sd.source),
        "sources": {c: f for c, f in cfg.sd.sources},
        "highways": cfg.sd.highways,
        "margin_m": cfg.sd.margin_m,
        "licence": licence,
    }
    if derived:
        out["simulated"] = True
        out["label"] = f"{SIMULATED_LABEL}:derived-from-hdmap:<format>:<map sha256[:8]> (rows' sd_source)"
    return out


def _hd_maps_section(inputs: list[BuildInput], records: list[dict]) -> dict:
    """AV2 (when it has inputs) and every HD map that was read: format, map_source, frames, its licence note."""
    maps = [i for i in inputs if isinstance(i, HDMapInput)]
    section: dict = {"source": "Argoverse 2", "licence": AV2_LICENCE}
    if not maps:
        return section
    if len(maps) == len(inputs):
        section = {"source": "HD-map files", "licence": "per map: files[].licence"}
    read = {m["input"]: m for r in records for m in r.get("hd_maps", [])}
    files = []
    for item in maps:
        if str(item.path) not in read:
            continue  # malformed: listed under skipped with its reason
        note = licence_note(item.path)
        files.append({**read[str(item.path)], "licence": note.to_json() if note else None})
    section["files"] = files
    return section
