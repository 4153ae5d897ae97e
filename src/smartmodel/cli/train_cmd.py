"""``smart train`` and ``smart calibrate``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .options import DEVICE, PRECISION, WORKERS


def train_cmd(
    pipeline: Path = typer.Argument(..., help="Training TOML (pipelines/train_tiny.toml)."),
    data: str = typer.Option(
        ..., "--data", help="Dataset folder or s3:// / gs:// URI (with splits.json for train/val splits)."
    ),
    out: Optional[Path] = typer.Option(None, "--out", help="Run folder (default runs/<pipeline name>)."),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", min=1),
    max_minutes: Optional[float] = typer.Option(
        None, "--max-minutes", min=0.0, help="Training-time budget in minutes (the pipeline's [train] max_minutes)."
    ),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, help="The run's [train] seed (weights, batch order)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its last.pt."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Start the run in --out over (deletes only run files)."),
    splits: Optional[str] = typer.Option(None, "--splits"),
    init_weights: Optional[str] = typer.Option(
        None,
        "--init-weights",
        help="Start from this checkpoint's weights (run folder or .pt; same configuration and modality): fine-tuning.",
    ),
    modality: Optional[str] = typer.Option(None, "--modality", help="Override the model's modality: both, sd or sat."),
    device: Optional[str] = DEVICE,
    precision: Optional[str] = PRECISION,
    workers: Optional[int] = WORKERS,
) -> None:
    """Train SMART from shards (DDP under torchrun: one process per GPU, or per CPU rank with gloo)."""
    from dataclasses import replace

    from ..train.run import load_train_config, train

    cfg = load_train_config(
        pipeline,
        max_steps=max_steps,
        max_minutes=max_minutes,
        seed=seed,
        device=device,
        precision=precision,
        num_workers=workers,
        init_weights=init_weights,
    )
    if modality:
        cfg = replace(cfg, overrides={**cfg.overrides, "modality": modality})
    out = out or Path("runs") / pipeline.stem
    result = train(cfg, data, out, resume=resume, overwrite=overwrite, splits_file=str(splits) if splits else None)
    typer.echo(f"run: {out} (step {result.get('step')}, loss {result.get('loss', float('nan')):.4f})", err=True)


def calibrate_cmd(
    ckpt: Path = typer.Argument(..., help="Run folder (the calibration is written next to its checkpoints)."),
    data: str = typer.Option(..., "--data", help="Dataset folder or s3:// / gs:// URI."),
    split: str = typer.Option("train", "--split", help="A training split (evaluation frames would leak)."),
    splits: Optional[str] = typer.Option(None, "--splits"),
    frames: int = typer.Option(400, "--frames", min=1, help="Frames to use, spread evenly over the split."),
    device: Optional[str] = DEVICE,
    precision: Optional[str] = PRECISION,
    workers: Optional[int] = WORKERS,
) -> None:
    """Calibrate the topology decision threshold on training frames → <run>/topology_calibration.json."""
    from ..inference.topology_calibration import calibrate_run

    cal, path = calibrate_run(ckpt, data, split, splits, frames, device or "auto", precision or "fp32", workers)
    grid = ", ".join(f"{t} → {v:.4f}" for t, v in cal.top_ll_by_threshold.items())
    typer.echo(
        f"topology threshold {cal.threshold:g} on {cal.n_frames} {split} frames (TOP_ll: {grid}) → {path}", err=True
    )
