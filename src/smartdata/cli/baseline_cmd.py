"""``smart baseline sd``: the SD-only heuristic baseline on a dataset (streamed, no torch)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..dataset.split_file import split_ids
from ..json_map_writer import JsonMapWriter
from ..sd.baseline import sd_baseline_dataset
from ..shards.reader import DatasetReader

app = typer.Typer(help="Baselines.", no_args_is_help=True)


@app.command("sd")
def sd_cmd(
    folder: Path = typer.Argument(..., help="Dataset folder."),
    out: Path = typer.Option(..., "--out", help="Predictions JSON (the evaluator's form)."),
    split: Optional[str] = typer.Option(None, "--split", help="train / val / test (default: every frame)."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
) -> None:
    """Lanes from OSM polylines: offsets by lane count and direction, connectors where roads meet."""
    keep = split_ids(folder, split, splits)
    rows = DatasetReader(folder).iter_rows(
        columns=["frame_id", "sd_points", "sd_highway", "sd_lanes", "sd_oneway"], frame_ids=keep
    )
    with JsonMapWriter(out) as writer:
        for frame_id, frame in sd_baseline_dataset(rows):
            writer.write(frame_id, frame)
    typer.echo(f"{writer.count} frames → {out}", err=True)
