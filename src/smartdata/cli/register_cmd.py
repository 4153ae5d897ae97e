"""``smart dataset register``: one imagery offset per area of a dataset, recorded in ``registration.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from ..errors import ConfigError
from ..registration.dataset_register import FRAMES_PER_AREA, register_dataset
from ..registration.registration_file import REGISTRATION_FILE
from ..registration.report import print_registration


def register_cmd(
    folder: Path = typer.Argument(..., help="Dataset folder."),
    split: Optional[str] = typer.Option(None, "--split", help="train / val / test (default: every frame)."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
    frames: int = typer.Option(FRAMES_PER_AREA, "--frames", help="Frames read per area (city, imagery source)."),
    as_json: bool = typer.Option(False, "--json", help="The registration as JSON on stdout."),
) -> None:
    """Estimate each area's imagery offset against the HD map from the GT lanes and the crops' markings, with its
    confidence; write registration.json beside the manifest (readers then correct the crops by it)."""
    if frames < 1:
        raise ConfigError(f"--frames must be ≥ 1, got {frames}")
    reg, _ = register_dataset(folder, split, frames, splits)
    if as_json:
        typer.echo(json.dumps({"registration": str(folder / REGISTRATION_FILE), **reg.to_json()}, indent=1))
        return
    console = Console()
    print_registration(reg, console)
    n = sum(1 for a in reg.areas if a.offset_m is not None)
    console.print(f"{n} of {len(reg.areas)} areas registered → {folder / REGISTRATION_FILE}", highlight=False)
