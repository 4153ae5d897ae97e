"""``smart baseline sd``: the SD-only heuristic baseline on a dataset (streamed; no torch)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(help="Baselines.", no_args_is_help=True)


@app.command("sd")
def sd_cmd(
    folder: Path = typer.Argument(..., help="Dataset folder."),
    out: Path = typer.Option(..., "--out", help="Predictions: .json (the evaluator's JSON form), .npz or .pkl."),
    split: Optional[str] = typer.Option(None, "--split", help="train / val / test (default: every frame)."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
) -> None:
    """Lanes from OSM polylines: offsets by lane count and direction, connectors where roads meet."""
    from smartdata.dataset.split_file import split_ids
    from smartdata.sd.baseline import sd_baseline_dataset
    from smartdata.shards.reader import DatasetReader

    from ..evaluation.write import LaneSetWriter, format_of

    format_of(out)  # an unknown suffix fails before any work
    keep = split_ids(folder, split, splits)
    columns = ["frame_id", "sd_points", "sd_highway", "sd_lanes", "sd_oneway"]
    rows = DatasetReader(folder).iter_rows(columns=columns, frame_ids=keep)
    with LaneSetWriter(out) as writer:
        for frame_id, frame in sd_baseline_dataset(rows):
            writer.write(frame_id, frame)
    typer.echo(f"{writer.count} frames → {out}", err=True)
