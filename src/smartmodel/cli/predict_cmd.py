"""``smart predict`` (streamed, batched, on a device) and ``smart show-pred``."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Optional

import typer

from .options import DEVICE, PRECISION, WORKERS


def predict_cmd(
    ckpt: Path = typer.Argument(..., help="Checkpoint (.pt) or run folder."),
    data: Path = typer.Option(..., "--data"),
    out: Path = typer.Option(
        ...,
        "--out",
        help="Predictions: .json (the evaluator's JSON form), .npz (compact, fastest for smart eval) or "
        ".pkl (the official OpenLane-V2 submission).",
    ),
    split: Optional[str] = typer.Option(None, "--split"),
    splits: Optional[Path] = typer.Option(None, "--splits"),
    batch_size: int = typer.Option(8, "--batch-size", min=1),
    topology_threshold: Optional[float] = typer.Option(
        None,
        "--topology-threshold",
        min=1e-6,
        max=1 - 1e-6,
        help="Topology score mapped to 0.5 (default: the run's topology_calibration.json, else 0.5).",
    ),
    junction_connectors: Optional[bool] = typer.Option(
        None,
        "--junction-connectors/--no-junction-connectors",
        help="Append Bézier connectors between lanes that meet at a junction (default: the model's "
        "[model] junction_connectors).",
    ),
    trace_axis: Optional[bool] = typer.Option(
        None,
        "--trace-axis/--no-trace-axis",
        help="Trace the satellite proposals along the direction field's axis, each lane oriented by its cells' vote "
        "(default: the model's [model] trace_axis; only for runs with sat_proposals).",
    ),
    border_snap_m: Optional[float] = typer.Option(
        None,
        "--border-snap-m",
        min=0.0,
        help="Lane ends within this many metres of the crop's border, heading out, are moved onto it (0: off; "
        "default: the model's [model] border_snap_m).",
    ),
    field_refine: Optional[bool] = typer.Option(
        None,
        "--field-refine/--no-field-refine",
        help="Move every lane onto the dense fields' centreline and lane ends (default: the model's [model] "
        "field_refine; only for runs with dense_aux).",
    ),
    field_rescore: Optional[float] = typer.Option(
        None,
        "--field-rescore",
        min=0.0,
        max=1.0,
        help="Weight W of the dense fields' check of every lane: score = σ(logit)^(1−W) · quality^W (0: off; "
        "default: the model's [model] field_rescore; only for runs with dense_aux).",
    ),
    device: Optional[str] = DEVICE,
    precision: Optional[str] = PRECISION,
    workers: Optional[int] = WORKERS,
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Progress bar with frames/s on stderr."),
) -> None:
    """Predict lane graphs for a dataset split."""
    from ..batch_stream import inference_loader
    from ..checkpoint import load_model
    from ..device import check_precision, resolve_device
    from ..evaluation.write import LaneSetWriter, format_of
    from ..inference import batched_outputs
    from ..model.junction_connectors import ConnectorSettings
    from ..topology_calibration import read_threshold

    format_of(out)  # an unknown suffix fails before any work
    dev = resolve_device(device or "auto")
    precision = check_precision(precision or "fp32")
    model, mcfg, post = load_model(ckpt, dev)
    if trace_axis is not None:
        model.cfg = dataclasses.replace(model.cfg, trace_axis=trace_axis)
    if field_refine is not None:
        model.cfg = dataclasses.replace(model.cfg, field_refine=field_refine)
    if field_rescore is not None:
        model.cfg = dataclasses.replace(model.cfg, field_rescore=field_rescore)
    threshold = topology_threshold if topology_threshold is not None else read_threshold(ckpt)
    use_connectors = mcfg.junction_connectors if junction_connectors is None else junction_connectors
    connectors = ConnectorSettings() if use_connectors else None
    snap_m = mcfg.border_snap_m if border_snap_m is None else border_snap_m
    loader, n = inference_loader(data, split, splits, mcfg, batch_size, workers, pin_memory=dev.type == "cuda")
    t0 = time.perf_counter()
    with LaneSetWriter(out) as writer, _bar(n, progress) as bar:
        for batch, outputs in batched_outputs(model, loader, dev, precision):
            for fid, frame in post(
                outputs, batch["frame_ids"], topology_threshold=threshold, connectors=connectors, border_snap_m=snap_m
            ).items():
                writer.write(fid, frame)
            bar.advance(len(batch["frame_ids"]))
    rate = writer.count / max(time.perf_counter() - t0, 1e-9)
    typer.echo(
        f"{writer.count} frames → {out} ({rate:.1f} frames/s, topology threshold {threshold:g}"
        f"{', junction connectors' if connectors else ''}{f', border snap {snap_m:g} m' if snap_m else ''}"
        f"{', axis tracing' if model.cfg.trace_axis else ''}"
        f"{', field refine' if model.cfg.field_refine else ''}"
        f"{f', field rescore {model.cfg.field_rescore:g}' if model.cfg.field_rescore else ''})",
        err=True,
    )


class _bar:
    """A rich progress bar on stderr (nothing when disabled)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled, self._p = total, enabled, None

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

    def __exit__(self, *_) -> None:
        if self._p is not None:
            self._p.stop()


def show_pred_cmd(
    pred: Path = typer.Argument(..., help="Predictions JSON."),
    data: Path = typer.Option(..., "--data"),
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
