"""``smart eval``: DET_l / TOP_ll (OpenLane-V2 v2.1). Imports no torch."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def eval_cmd(
    gt: Path = typer.Option(
        ..., "--gt", help="Ground truth: our JSON, .npz, an OpenLane-V2 pickle, or a dataset folder."
    ),
    pred: Path = typer.Option(..., "--pred", help="Predictions: our JSON, .npz, or the official submission pickle."),
    split: Optional[str] = typer.Option(None, "--split", help="With a dataset folder as --gt: the split to evaluate."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
    as_json: bool = typer.Option(False, "--json", help="One JSON object on stdout."),
    by: Optional[str] = typer.Option(None, "--by", help="Also report per group of a frame field, e.g. city."),
    det_t: Optional[float] = typer.Option(None, "--det-t", help="DET_t from a traffic-element evaluation (for OLS)."),
    top_lt: Optional[float] = typer.Option(None, "--top-lt", help="TOP_lt from a traffic-element evaluation."),
    strict: bool = typer.Option(False, "--strict", help="Fail (not warn) when prediction frames have no topology."),
) -> None:
    """DET_l and TOP_ll (OpenLane-V2 v2.1), identical to the official devkit."""
    from smartdata.cli.common import emit_json

    from ..errors import EvaluationInputError
    from ..evaluation.evaluate import evaluate
    from ..evaluation.io import load_lane_sets
    from ..evaluation.mapping import TOPOLOGY_MISSING
    from ..evaluation.report import print_table

    gt_sets = load_lane_sets(gt, is_gt=True, split=split, splits_file=str(splits) if splits else None)
    if not gt_sets:
        where = f"split {split!r} of {gt}" if split else str(gt)
        raise EvaluationInputError(f"{where}: no ground-truth frames to evaluate (an empty evaluation scores nothing)")
    pred_sets = load_lane_sets(pred, is_gt=False)
    missing = sum(1 for s in pred_sets.values() if (s.meta or {}).get(TOPOLOGY_MISSING))
    if missing:
        message = (
            f"{pred}: {missing} of {len(pred_sets)} prediction frames have lanes but no topology_lclc; "
            "their links score nothing in TOP_ll"
        )
        if strict:
            raise EvaluationInputError(message)
        typer.echo(f"warning: {message}", err=True)
    result = evaluate(gt_sets, pred_sets, det_t=det_t, top_lt=top_lt, by=by)
    if as_json:
        emit_json(result.to_json())
    else:
        print_table(result)
