"""``smart dataset``: build, plan, split, info, show, gt."""

from __future__ import annotations

import json
import tempfile
from collections import Counter
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console

from ..atomic import atomic_write_json
from ..dataset.build import build_dataset, check_inputs_fit, discover_all, quality_problem, run_plan
from ..dataset.executors import default_workers
from ..dataset.gt_export import ground_truth_json
from ..dataset.pipeline_config import load_pipeline
from ..dataset.plan_report import make_plan_report, print_plan
from ..dataset.preview import write_preview
from ..dataset.splits import footprints_from_path, geo_disjoint_split
from ..dataset.summary import print_summary
from ..errors import ConfigError
from ..registration.crop_correction import corrected_row, dataset_correction
from ..registration.registration_file import read_registration
from ..registration.report import print_registration
from ..shards.reader import DatasetReader
from ..storage.location import Location, as_location
from ..storage.object_writes import write_bytes, write_json
from .register_cmd import register_cmd

app = typer.Typer(help="Datasets of Parquet shards: build, split, inspect.", no_args_is_help=True)
app.command("register")(register_cmd)


@app.command("build")
def build_cmd(
    pipeline: Path = typer.Argument(..., help="Pipeline TOML (pipelines/sample.toml is the embedded default)."),
    out: Optional[str] = typer.Option(
        None, "--out", help="Dataset folder, or an s3:// / gs:// URI (default out/<name>)."
    ),
    workers: Optional[int] = typer.Option(None, "--workers", help="Worker processes (default: one per core)."),
    executor: str = typer.Option("local", "--executor", help="local (process pool) or ray."),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace an existing dataset (deletes only the files a build wrote)."
    ),
    strict: bool = typer.Option(False, "--strict", help="Stop at the first bad input instead of skipping it."),
    preview: bool = typer.Option(True, "--preview/--no-preview", help="Write preview.png of one frame."),
) -> None:
    """Plan, prefetch, build shards and the manifest; resumable, idempotent, appends new inputs."""
    cfg = load_pipeline(pipeline)
    where = as_location(out, "--out") if out else Path("out") / cfg.name
    console = Console(stderr=True)
    result = build_dataset(cfg, where, workers, executor, overwrite, strict, console)
    if result.up_to_date:
        return
    problem = quality_problem(result.manifest, cfg.max_skipped_fraction, where)
    if problem:  # a short report: the reasons by kind, the file listing every skipped frame
        console.print("[red]build failed[/red]: ", end="")
        console.print(problem, highlight=False, soft_wrap=True, markup=False)
        console.print(f"dataset: {where} ({result.manifest['counts']['frames']} frames in {result.seconds:.1f} s)")
        raise typer.Exit(1)
    reader = DatasetReader(where)
    cities = Counter(r["city"] for r in reader.iter_rows(columns=["city", "frame_id"]))
    print_summary(result.manifest, console, cities)
    if preview and result.manifest["counts"]["frames"]:
        ids = reader.frame_ids()
        best = max(
            reader.iter_rows(columns=None, frame_ids=set(ids[:: max(1, len(ids) // 20)])),
            key=lambda r: len(r["lane_points"]),
        )
        _write_preview(best, where / "preview.png")
        console.print(f"preview of {best['frame_id']}: {where / 'preview.png'}")
    console.print(f"dataset: {where} ({result.manifest['counts']['frames']} frames in {result.seconds:.1f} s)")


def _write_preview(row: dict, target: Location) -> None:
    """``preview.png`` on disk, or made locally and put in the store."""
    if isinstance(target, Path):
        write_preview(row, target)
        return
    with tempfile.TemporaryDirectory() as tmp:
        write_preview(row, Path(tmp) / target.name)
        write_bytes(target, (Path(tmp) / target.name).read_bytes())


@app.command("plan")
def plan_cmd(
    pipeline: Path = typer.Argument(..., help="Pipeline TOML."),
    workers: Optional[int] = typer.Option(
        None, "--workers", help="Worker processes for planning (default: one per core)."
    ),
    as_json: bool = typer.Option(False, "--json", help="The plan as JSON on stdout."),
) -> None:
    """Frames, unique tiles to fetch vs cached, download time at the rate limit, SD extracts to clip."""
    cfg = load_pipeline(pipeline)
    console = Console(stderr=True)
    inputs, errors = discover_all(cfg, strict=False)
    check_inputs_fit(cfg, inputs)
    for e in errors[:20]:
        console.print(f"[yellow]skipped[/yellow] {e['input']}: {e['reason']}")
    plan = run_plan(cfg, inputs, workers or cfg.workers or default_workers(), console)
    report = make_plan_report(cfg, len(inputs), plan)
    if as_json:
        typer.echo(json.dumps(report.to_json(), indent=1))
    else:
        print_plan(report, Console())
    if report.over_max_tiles:
        console.print(
            f"[red]a build would stop[/red]: {report.tiles_to_fetch} tiles to fetch > "
            f"[imagery] max_tiles = {report.max_tiles}"
        )


@app.command("split")
def split_cmd(
    dirs: List[str] = typer.Argument(
        ..., help="Dataset folders (or s3:// / gs:// URIs) and/or frames JSON lists (smart av2 frames --json)."
    ),
    out: Optional[str] = typer.Option(
        None, "--out", help="SPLITS.json to write (default: <dataset>/splits.json for one dataset)."
    ),
    geo_disjoint: bool = typer.Option(False, "--geo-disjoint", help="Split by geographic cells (required)."),
    cell_m: float = typer.Option(200.0, "--cell-m"),
    val: float = typer.Option(0.15, "--val"),
    test: float = typer.Option(0.0, "--test"),
    seed: int = typer.Option(0, "--seed"),
    buffer_m: float = typer.Option(0.0, "--buffer-m", help="Minimum gap between train and val/test footprints."),
) -> None:
    """Geo-disjoint train/val/test splits; prints the leakage report."""
    if not geo_disjoint:
        raise ConfigError("only geo-disjoint splits are offered: pass --geo-disjoint")
    frames = [f for d in dirs for f in footprints_from_path(d)]
    dup = [k for k, n in Counter(f.frame_id for f in frames).items() if n > 1]
    if dup:
        raise ConfigError(
            f"frame id {dup[0]!r} appears in more than one input; frame ids must be unique across datasets"
        )
    if out is None:
        if len(dirs) != 1 or not as_location(dirs[0]).is_dir():
            raise ConfigError(
                "give --out SPLITS.json: the default <dataset>/splits.json needs exactly one dataset folder"
            )
        target = as_location(dirs[0]) / "splits.json"
    else:
        target = as_location(out, "--out")
    res = geo_disjoint_split(frames, cell_m, val, test, seed, buffer_m)
    for name, wanted in (("val", val), ("test", test)):
        if wanted > 0 and not res.splits.get(name):
            typer.echo(
                f"warning: split {name!r} is empty: {len(frames)} frames fall in too few {cell_m:g} m cells to give "
                f"{wanted:g} of them to {name}; lower --cell-m or add frames",
                err=True,
            )
    if not res.splits.get("train"):
        typer.echo(
            f"warning: split 'train' is empty ({len(frames)} frames); lower --val/--test or add frames", err=True
        )
    write_json(target, res.splits)
    typer.echo(json.dumps({"splits": str(target), **res.report()}, indent=1))


@app.command("info")
def info_cmd(
    folder: str = typer.Argument(..., help="Dataset folder or s3:// / gs:// URI."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Counts, sizes, cities, sources and skipped inputs of a dataset."""
    reader = DatasetReader(folder)
    cities = Counter(r["city"] for r in reader.iter_rows(columns=["city", "frame_id"]))
    reg = read_registration(folder)
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "counts": reader.manifest.get("counts", {}),
                    "cities": cities,
                    "sources": reader.manifest.get("sources", {}),
                    "skipped": reader.manifest.get("skipped", []),
                    "registration": reg.to_json() if reg else None,
                }
            )
        )
        return
    print_summary(reader.manifest, Console(), cities)
    if reg is not None:
        print_registration(reg, Console())


@app.command("show")
def show_cmd(
    folder: str = typer.Argument(..., help="Dataset folder or s3:// / gs:// URI."),
    frame_id: str = typer.Argument(...),
    out: Path = typer.Option(..., "--out"),
) -> None:
    """PNG of one frame: satellite crop (corrected by the dataset's registration.json), SD polylines, ground-truth
    lanes with direction arrows."""
    write_preview(corrected_row(DatasetReader(folder).row(frame_id), dataset_correction(folder)), out)


@app.command("gt")
def gt_cmd(
    folder: str = typer.Argument(..., help="Dataset folder or s3:// / gs:// URI."),
    out: Path = typer.Option(..., "--out"),
    split: Optional[str] = typer.Option(None, "--split", help="train / val / test (default: every frame)."),
    splits: Optional[str] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
) -> None:
    """The dataset's ground truth in the evaluator's JSON form."""
    gt = ground_truth_json(folder, split, splits)
    atomic_write_json(out, gt)
    typer.echo(f"{len(gt)} frames → {out}", err=True)
