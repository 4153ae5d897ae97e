"""``smart sat register``: a check users run on their own imagery: the offset of an imagery source against an HD
map (or of a dataset's areas), printed per area, and a before/after picture."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from ..errors import ConfigError
from ..registration.before_after import best_frame, write_before_after
from ..registration.dataset_register import FRAMES_PER_AREA, area_rows
from ..registration.estimator import area_key, estimate_areas


def sat_register_cmd(
    dataset: Optional[Path] = typer.Argument(None, help="A dataset folder (instead of --source and --hdmap)."),
    source: Optional[str] = typer.Option(None, "--source", help="Imagery source, as `smart sat crop --source`."),
    hdmap: Optional[Path] = typer.Option(None, "--hdmap", help="HD-map file whose lanes the frames drive along."),
    frames: int = typer.Option(FRAMES_PER_AREA, "--frames", help="Frames per area (along the map: poses 10 m apart)."),
    out: Path = typer.Option(Path("registration.png"), "--out", help="Before/after picture (PNG; one per area)."),
    cache_dir: Path = typer.Option(Path("cache"), "--cache-dir", help="Root of the tile cache."),
    cache_only: bool = typer.Option(False, "--cache-only", help="Never touch the network."),
    as_json: bool = typer.Option(False, "--json", help="The estimates as JSON on stdout."),
) -> None:
    """Estimate the imagery's offset against the HD lanes per area (city, imagery source) and draw one frame's crop
    with its lanes, uncorrected and corrected. Nothing is written into a dataset (`smart dataset register` does)."""
    if frames < 1:
        raise ConfigError(f"--frames must be ≥ 1, got {frames}")
    if dataset is not None:
        if source or hdmap:
            raise ConfigError("give a dataset folder, or --source and --hdmap, not both")
        rows = list(area_rows(dataset, None, frames))
    elif source and hdmap:
        from ..registration.hdmap_frames import rows_over_hd_map

        rows = rows_over_hd_map(source, hdmap, frames, cache_dir, cache_only)
    else:
        raise ConfigError("give a dataset folder, or both --source S and --hdmap MAP")
    estimates = estimate_areas(rows)
    pictures = {}
    for k, est in enumerate(estimates):
        path = out if len(estimates) == 1 else out.with_name(f"{out.stem}-{k}{out.suffix}")
        mine = [r for r in rows if area_key(r) == (est.city, est.sat_source)]
        offset = (est.east_m, est.north_m) if est.east_m is not None and est.north_m is not None else None
        write_before_after(best_frame(mine), offset, path)
        pictures[(est.city, est.sat_source)] = path
    if as_json:
        areas = [{**asdict(e), "picture": str(pictures[(e.city, e.sat_source)])} for e in estimates]
        typer.echo(json.dumps({"areas": areas}, indent=1))
        return
    console = Console()
    for e in estimates:
        where = f"{e.city} ({e.sat_source})"
        if e.east_m is None or e.north_m is None:
            console.print(f"{where}: no offset: {e.reason}", highlight=False, markup=False, soft_wrap=True)
        else:
            console.print(
                f"{where}: the imagery sits {e.east_m:+.2f} m east, {e.north_m:+.2f} m north of the HD map "
                f"({e.n_frames} frames, sharpness {e.peak_sharpness:.2f}, halves {e.halves_m:.2f} m, "
                f"bootstrap {e.bootstrap_m:.2f} m)",
                highlight=False,
                soft_wrap=True,
            )
        console.print(f"  before | after: {pictures[(e.city, e.sat_source)]}", highlight=False, soft_wrap=True)
