"""``smart priors export``: fused BEV prior features per frame for online models."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .options import DEVICE, WORKERS

app = typer.Typer(help="Prior features for online models.", no_args_is_help=True)


@app.command("export")
def priors_export_cmd(
    ckpt: Path = typer.Argument(...),
    data: Path = typer.Option(..., "--data"),
    out: Path = typer.Option(..., "--out"),
    split: Optional[str] = typer.Option(None, "--split"),
    splits: Optional[Path] = typer.Option(None, "--splits"),
    device: Optional[str] = DEVICE,
    workers: Optional[int] = WORKERS,
) -> None:
    """Fused BEV prior features per frame (float16, keyed by frame id)."""
    from ..priors import export_priors

    index = export_priors(ckpt, data, split, splits, out, device=device or "auto", workers=workers)
    typer.echo(f"{len(index['frames'])} frames → {out}", err=True)
