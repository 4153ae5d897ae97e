"""``smart`` sub-commands of smartmodel: eval (and, when the model lands, train / predict / priors).

Each command is a thin call into one library function; heavy imports happen inside the commands.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def eval_cmd(
    gt: Path = typer.Option(..., "--gt", help="Ground truth: our JSON, an OpenLane-V2 pickle, or a dataset folder."),
    pred: Path = typer.Option(..., "--pred", help="Predictions: our JSON or the official submission pickle."),
    split: Optional[str] = typer.Option(None, "--split", help="With a dataset folder as --gt: the split to evaluate."),
    splits: Optional[Path] = typer.Option(None, "--splits", help="Splits file (default <dataset>/splits.json)."),
    as_json: bool = typer.Option(False, "--json", help="One JSON object on stdout."),
    by: Optional[str] = typer.Option(None, "--by", help="Also report per group of a frame field, e.g. city."),
    det_t: Optional[float] = typer.Option(None, "--det-t", help="DET_t from a traffic-element evaluation (for OLS)."),
    top_lt: Optional[float] = typer.Option(None, "--top-lt", help="TOP_lt from a traffic-element evaluation (for OLS)."),
) -> None:
    """DET_l and TOP_ll (OpenLane-V2 v2.1), identical to the official devkit."""
    from .evaluation.evaluate import evaluate
    from .evaluation.io import load_lane_sets
    from .evaluation.report import print_table

    gt_sets = load_lane_sets(gt, is_gt=True, split=split, splits_file=str(splits) if splits else None)
    pred_sets = load_lane_sets(pred, is_gt=False)
    result = evaluate(gt_sets, pred_sets, det_t=det_t, top_lt=top_lt, by=by)
    if as_json:
        from smartdata.cli.common import emit_json

        emit_json(result.to_json())
    else:
        print_table(result)


def train_cmd(
    pipeline: Path = typer.Argument(..., help="Training TOML (pipelines/train_tiny.toml)."),
    data: Path = typer.Option(..., "--data", help="Dataset folder (with splits.json for train/val splits)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Run folder (default runs/<pipeline name>)."),
    max_steps: Optional[int] = typer.Option(None, "--max-steps"),
    resume: bool = typer.Option(False, "--resume", help="Continue from <out>/last.pt."),
    splits: Optional[Path] = typer.Option(None, "--splits"),
    modality: Optional[str] = typer.Option(None, "--modality", help="Override the model's modality: both, sd or sat."),
) -> None:
    """Train SMART from shards (DDP under torchrun)."""
    from dataclasses import replace

    from .training import load_train_config, train

    cfg = load_train_config(pipeline, max_steps=max_steps)
    if modality:
        cfg = replace(cfg, overrides={**cfg.overrides, "modality": modality})
    out = out or Path("runs") / pipeline.stem
    result = train(cfg, data, out, resume=resume, splits_file=str(splits) if splits else None)
    typer.echo(f"run: {out} (step {result.get('step')}, loss {result.get('loss', float('nan')):.4f})", err=True)


def predict_cmd(
    ckpt: Path = typer.Argument(..., help="Checkpoint (.pt) or run folder."),
    data: Path = typer.Option(..., "--data"),
    out: Path = typer.Option(..., "--out", help="Predictions JSON (the evaluator's form)."),
    split: Optional[str] = typer.Option(None, "--split"),
    splits: Optional[Path] = typer.Option(None, "--splits"),
    batch_size: int = typer.Option(8, "--batch-size"),
    topology_threshold: Optional[float] = typer.Option(
        None, "--topology-threshold", min=1e-6, max=1 - 1e-6,
        help="Topology score mapped to 0.5 (default: the run's topology_calibration.json, else 0.5)."),
) -> None:
    """Predict lane graphs for a dataset split."""
    from smartdata.atomic import atomic_write_json

    from .data import ShardDataset
    from .inference import batched_outputs
    from .topology_calibration import read_threshold
    from .training import load_model

    model, mcfg, post = load_model(ckpt)
    threshold = topology_threshold if topology_threshold is not None else read_threshold(ckpt)
    ds = ShardDataset(data, split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines, splits)
    preds = {}
    for batch, outputs in batched_outputs(model, ds, batch_size):
        preds.update(post(outputs, batch["frame_ids"], topology_threshold=threshold))
    atomic_write_json(out, preds)
    typer.echo(f"{len(preds)} frames → {out} (topology threshold {threshold:g})", err=True)


def calibrate_cmd(
    ckpt: Path = typer.Argument(..., help="Run folder (the calibration is written next to its checkpoints)."),
    data: Path = typer.Option(..., "--data"),
    split: str = typer.Option("train", "--split", help="A training split: calibrating on evaluation frames would leak."),
    splits: Optional[Path] = typer.Option(None, "--splits"),
    frames: int = typer.Option(400, "--frames", min=1, help="Frames to use, spread evenly over the split."),
) -> None:
    """Calibrate the topology decision threshold on training frames → <run>/topology_calibration.json."""
    from .data import ShardDataset, load_samples
    from .topology_calibration import calibrate_topology_threshold, write_calibration
    from .training import load_model

    model, mcfg, _ = load_model(ckpt)
    ids = ShardDataset(data, split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines, splits).frame_ids()
    step = max(1, len(ids) // frames)
    chosen = set(ids[::step][:frames])
    samples = load_samples(data, split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines, splits, frame_ids=chosen)
    cal = calibrate_topology_threshold(model, samples, split)
    path = write_calibration(ckpt if ckpt.is_dir() else ckpt.parent, cal)
    grid = ", ".join(f"{t} → {v:.4f}" for t, v in cal.top_ll_by_threshold.items())
    typer.echo(f"topology threshold {cal.threshold:g} on {cal.n_frames} {split} frames (TOP_ll: {grid}) → {path}", err=True)


def show_pred_cmd(
    pred: Path = typer.Argument(..., help="Predictions JSON."),
    data: Path = typer.Option(..., "--data"),
    frame_id: str = typer.Option(..., "--frame-id"),
    out: Path = typer.Option(..., "--out"),
    min_score: float = typer.Option(0.1, "--min-score", help="Lowest lane score drawn (quality-focal scores read ≈ exp(−d / 2 m) of the expected error d)."),
) -> None:
    """PNG: ground truth (cyan) and predicted lanes (magenta) over the satellite crop."""
    import json

    from smartdata.dataset.preview import write_preview
    from smartdata.shards.reader import DatasetReader

    p = json.loads(pred.read_text())
    if frame_id not in p:
        from .errors import DataError

        raise DataError(f"{pred}: no prediction for frame {frame_id!r}")
    lanes = [l["points"] for l in p[frame_id]["lane_centerline"] if l["confidence"] >= min_score]
    write_preview(DatasetReader(data).row(frame_id), out, extra_lanes=lanes)


priors_app = typer.Typer(help="Prior features for online models.", no_args_is_help=True)


@priors_app.command("export")
def priors_export_cmd(
    ckpt: Path = typer.Argument(...),
    data: Path = typer.Option(..., "--data"),
    out: Path = typer.Option(..., "--out"),
    split: Optional[str] = typer.Option(None, "--split"),
) -> None:
    """Fused BEV prior features per frame (float16, keyed by frame id)."""
    from .data import ShardDataset
    from .priors import export_priors
    from .training import load_model

    _, mcfg, _ = load_model(ckpt)
    index = export_priors(ckpt, iter(ShardDataset(data, split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines)), out)
    typer.echo(f"{len(index['frames'])} frames → {out}", err=True)


def register(app: typer.Typer) -> None:
    app.command("eval")(eval_cmd)
    app.command("train")(train_cmd)
    app.command("predict")(predict_cmd)
    app.command("calibrate")(calibrate_cmd)
    app.command("show-pred")(show_pred_cmd)
    app.add_typer(priors_app, name="priors")
