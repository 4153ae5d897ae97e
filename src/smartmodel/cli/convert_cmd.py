"""``smart convert``: lane sets from one form to another (``.json``, ``.npz``, ``.pkl``, by suffix). Imports no torch.

The usual use: a dataset's ground truth (its folder, or the JSON of ``smart dataset gt``) to ``.npz`` once, which
``smart eval`` then reads in a fraction of the JSON's time on every evaluation.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def convert_cmd(
    source: Path = typer.Argument(..., help="Lane sets: .json, .npz, .pkl, or (with --gt) a dataset folder."),
    out: Path = typer.Option(..., "--out", help="The converted file: .json, .npz or .pkl, by its suffix."),
    gt: bool = typer.Option(False, "--gt", help="Ground truth (no confidences), not predictions."),
    split: Optional[str] = typer.Option(None, "--split", help="With a dataset folder: the split to export."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
) -> None:
    """Convert ground truth or predictions between the evaluator's forms; frames, lanes, topology, confidences and
    per-frame fields (city) carry over, so `smart eval` scores the result exactly as the source."""
    from ..evaluation.io import load_lane_sets
    from ..evaluation.write import write_ground_truth, write_predictions

    lanes = load_lane_sets(source, is_gt=gt, split=split, splits_file=str(splits) if splits else None)
    n = (write_ground_truth if gt else write_predictions)(out, lanes)
    typer.echo(f"{n} frames → {out}", err=True)
