"""``smart predict`` (streamed, batched, on a device) and ``smart show-pred``."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer

from .options import DEVICE, PRECISION, WORKERS

if TYPE_CHECKING:  # rich, torch and the model are imported by the commands that need them
    from collections.abc import Iterable, Iterator

    import torch
    from rich.progress import Progress

    from ..data.contracts import Batch
    from ..inference.predict_config import PredictConfig
    from ..train.checkpoint import LoadedModel


def predict_cmd(
    ckpt: Path = typer.Argument(..., help="Checkpoint (.pt) or run folder."),
    data: str = typer.Option(..., "--data", help="Dataset folder or s3:// / gs:// URI."),
    out: Path = typer.Option(
        ...,
        "--out",
        help="Predictions: .json (the evaluator's JSON form), .npz (compact, fastest for smart eval) or "
        ".pkl (the official OpenLane-V2 submission).",
    ),
    split: Optional[str] = typer.Option(None, "--split"),
    splits: Optional[str] = typer.Option(None, "--splits"),
    batch_size: Optional[int] = typer.Option(
        None, "--batch-size", min=1, help="Default: the run's [predict] batch_size."
    ),
    topology_threshold: Optional[float] = typer.Option(
        None,
        "--topology-threshold",
        min=1e-6,
        max=1 - 1e-6,
        help="Topology score mapped to 0.5 (default: the run's [predict] topology_threshold: its "
        "topology_calibration.json, else 0.5).",
    ),
    junction_connectors: Optional[bool] = typer.Option(
        None,
        "--junction-connectors/--no-junction-connectors",
        help="Append Bézier connectors between lanes that meet at a junction (default: the run's [predict] "
        "junction_connectors).",
    ),
    border_snap_m: Optional[float] = typer.Option(
        None,
        "--border-snap-m",
        min=0.0,
        help="Lane ends within this many metres of the crop's border, heading out, are moved onto it (0: off; "
        "default: the run's [predict] border_snap_m).",
    ),
    trace_axis: Optional[bool] = typer.Option(
        None,
        "--trace-axis/--no-trace-axis",
        help="Trace the satellite proposals along the direction map's axis (default: the model's [model] "
        "trace_axis; only for runs with sat_proposals).",
    ),
    device: Optional[str] = DEVICE,
    precision: Optional[str] = PRECISION,
    workers: Optional[int] = WORKERS,
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Progress bar with frames/s on stderr."),
) -> None:
    """Predict lane graphs for a dataset split, with the run's [predict] settings unless overridden."""
    from ..data.batch_stream import inference_loader
    from ..data.imagery_registration import unregistered_note
    from ..evaluation.write import LaneSetWriter, format_of
    from ..inference.topology_calibration import run_threshold
    from ..train.checkpoint import checkpoint_path, load_run
    from ..train.device import check_precision, resolve_device

    format_of(out)  # an unknown suffix fails before any work
    dev = resolve_device(device or "auto")
    precision = check_precision(precision or "fp32")
    run = load_run(ckpt, dev)
    if trace_axis is not None:
        run.model.cfg = dataclasses.replace(run.model.cfg, trace_axis=trace_axis)
    overrides: dict[str, Any] = {
        k: v
        for k, v in dict(
            junction_connectors=junction_connectors,
            border_snap_m=border_snap_m,
            topology_threshold=topology_threshold,
            batch_size=batch_size,
        ).items()
        if v is not None
    }
    settings = dataclasses.replace(run.predict, **overrides)
    threshold = run_threshold(ckpt, settings)
    loader, n = inference_loader(
        data, split, splits, run.config, settings.batch_size, workers, pin_memory=dev.type == "cuda"
    )
    t0 = time.perf_counter()
    with LaneSetWriter(out) as writer, _bar(n, progress) as bar:
        for frame_id, frame in predicted_frames(run, loader, dev, precision, settings, threshold):
            writer.write(frame_id, frame)
            bar.advance(1)
    rate = writer.count / max(time.perf_counter() - t0, 1e-9)
    snap_m = settings.border_snap_m
    typer.echo(
        f"{writer.count} frames → {out} ({rate:.1f} frames/s, topology threshold {threshold:g}"
        f"{', junction connectors' if settings.junction_connectors else ''}"
        f"{f', border snap {snap_m:g} m' if snap_m else ''}"
        f"{', axis tracing' if run.model.cfg.trace_axis and run.model.cfg.sat_proposals else ''})",
        err=True,
    )
    note = unregistered_note(run.config, data, checkpoint_path(ckpt).parent)
    if note:
        typer.echo(note, err=True)


def predicted_frames(
    run: LoadedModel,
    loader: Iterable[Batch],
    device: torch.device,
    precision: str,
    settings: PredictConfig,
    threshold: float,
) -> Iterator[tuple[str, dict]]:
    """``(frame id, frame in the evaluator's JSON form)`` for every frame of ``loader``."""
    from ..inference.model_outputs import batched_outputs

    connectors = settings.connectors()
    for batch, outputs in batched_outputs(run.model, loader, device, precision):
        yield from run.postprocess(
            outputs,
            batch["frame_ids"],
            topology_threshold=threshold,
            connectors=connectors,
            border_snap_m=settings.border_snap_m,
        ).items()


class _bar:
    """A rich progress bar on stderr (nothing when disabled)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self._p: Progress | None = None

    def __enter__(self) -> "_bar":
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._p = Progress(
                TextColumn("predict"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]:.1f} frames/s"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self._task = self._p.add_task("predict", total=self.total, rate=0.0)
            self._t0 = time.perf_counter()
            self._done = 0
            self._p.start()
        return self

    def advance(self, n: int) -> None:
        if self._p is not None:
            self._done += n
            rate = self._done / max(time.perf_counter() - self._t0, 1e-9)
            self._p.update(self._task, advance=n, rate=rate)

    def __exit__(self, *_: object) -> None:
        if self._p is not None:
            self._p.stop()


def show_pred_cmd(
    pred: Path = typer.Argument(..., help="Predictions JSON."),
    data: str = typer.Option(..., "--data", help="Dataset folder or s3:// / gs:// URI."),
    frame_id: str = typer.Option(..., "--frame-id"),
    out: Path = typer.Option(..., "--out"),
    min_score: float = typer.Option(
        0.1, "--min-score", help="Lowest lane score drawn (quality-focal scores read ≈ exp(−d / 2 m))."
    ),
) -> None:
    """PNG: ground truth (cyan) and predicted lanes (magenta) over the satellite crop."""
    import json

    from smartdata.dataset.preview import write_preview
    from smartdata.shards.reader import DatasetReader

    from ..errors import DataError

    try:
        p = json.loads(pred.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{pred}: cannot read predictions ({type(exc).__name__}: {exc})") from None
    if frame_id not in p:
        raise DataError(f"{pred}: no prediction for frame {frame_id!r}")
    lanes = [ln["points"] for ln in p[frame_id]["lane_centerline"] if ln["confidence"] >= min_score]
    write_preview(DatasetReader(data).row(frame_id), out, extra_lanes=lanes)
