"""The topology decision threshold of a trained run, calibrated on training frames.

TOP_ll counts a predicted lane link only when its score is above 0.5, and an unmatched ground-truth lane
fills its row with 0.5 + 2⁻²³ (see ``evaluation.top``), so a true link scored 0.3 earns nothing while a
false link scored 0.6 costs nothing as long as it ranks below the true ones. Focal loss with α = 0.25 (the
topology loss) trains scores that are under-confident for the rare positive links, so the cut that best
separates them is usually below 0.5. ``calibrate_topology_threshold`` predicts a subset of the *training*
split once, scores every threshold of a grid with the evaluator (a threshold t maps logit(t) to 0.5, a
monotone shift that keeps every ranking) and keeps the best; ``smart predict`` applies it from
``<run>/topology_calibration.json``. Validation frames are never looked at.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from smartdata.atomic import atomic_write_json

from ..errors import DataError
from .model_outputs import batched_outputs, prediction_lane_sets, target_lane_sets
from .predict_config import PLAIN, PredictConfig

if TYPE_CHECKING:
    import torch

    from ..data.contracts import Batch

CALIBRATION_FILE = "topology_calibration.json"
THRESHOLD_GRID = (0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1, 0.07, 0.05)


@dataclass(frozen=True)
class TopologyCalibration:
    threshold: float  # the topology score that the predictions map to 0.5
    split: str  # where it was measured (a training split)
    n_frames: int
    top_ll_by_threshold: dict[str, float]  # TOP_ll on those frames for every threshold of the grid
    checkpoint_sha256: str = ""  # the checkpoint it was computed for; predict refuses another one


def calibrate_topology_threshold(
    model: torch.nn.Module,
    batches: Iterable[Batch],
    split: str,
    device: torch.device | None = None,
    precision: str = "fp32",
    grid: tuple[float, ...] = THRESHOLD_GRID,
    settings: PredictConfig = PLAIN,
) -> TopologyCalibration:
    """Best TOP_ll threshold of ``grid`` on the frames of ``batches`` (ties go to the threshold nearest 0.5),
    with the post-processing of ``settings`` (junction connectors, border snap; none by default). The frames are
    predicted once; each threshold only re-shifts the link scores (arrays, no JSON)."""
    from ..evaluation.evaluate import evaluate

    outs, gts = [], {}
    for batch, out in batched_outputs(model, batches, device, precision):
        outs.append(({k: out[k].cpu() for k in ("pred_logits", "pred_points", "pred_topology")}, batch["frame_ids"]))
        gts.update(target_lane_sets(batch))
    if not gts:
        raise DataError(f"no {split!r} frames to calibrate the topology threshold on: check the split file")
    scores = {}
    connectors = settings.connectors()
    for t in grid:
        preds = {}
        for out, ids in outs:
            preds.update(prediction_lane_sets(out, ids, t, connectors, settings.border_snap_m))
        scores[t] = evaluate(gts, preds).TOP_ll
    best = max(grid, key=lambda t: (round(scores[t], 6), -abs(t - 0.5)))
    return TopologyCalibration(best, split, len(gts), {f"{t:g}": scores[t] for t in grid})


def calibrate_run(
    ckpt: str | Path,
    data: str | Path,
    split: str,
    splits_file: str | Path | None,
    frames: int,
    device: str = "auto",
    precision: str = "fp32",
    workers: int | None = None,
) -> tuple[TopologyCalibration, Path]:
    """Calibrate the run at ``ckpt`` on ``frames`` frames spread evenly over ``split``; write the calibration
    next to the checkpoint, tied to it by its sha256."""
    from ..data.batch_stream import inference_loader
    from ..data.shard_index import RowGroupIndex
    from ..train.checkpoint import checkpoint_path, file_digest, load_run
    from ..train.device import resolve_device

    dev = resolve_device(device)
    run = load_run(ckpt, dev)
    ids = RowGroupIndex.build(data, split, splits_file).frame_ids()
    step = max(1, len(ids) // frames)
    chosen = set(ids[::step][:frames])
    loader, _ = inference_loader(
        data,
        split,
        splits_file,
        run.config,
        run.predict.batch_size,
        workers,
        frame_ids=chosen,
        pin_memory=dev.type == "cuda",
    )
    cal = calibrate_topology_threshold(run.model, loader, split, dev, precision, settings=run.predict)
    cal = replace(cal, checkpoint_sha256=file_digest(ckpt))
    return cal, write_calibration(checkpoint_path(ckpt).parent, cal)


def write_calibration(run_dir: str | Path, cal: TopologyCalibration) -> Path:
    path = Path(run_dir) / CALIBRATION_FILE
    atomic_write_json(path, asdict(cal))
    return path


def run_threshold(ckpt: str | Path, settings: PredictConfig) -> float:
    """The topology decision threshold a prediction of the run ``ckpt`` uses: ``[predict] topology_threshold`` when
    it is a number, else the run's calibration (``read_threshold``)."""
    return settings.fixed_threshold or read_threshold(ckpt)


def read_threshold(ckpt: str | Path) -> float:
    """The calibrated threshold of the run that holds ``ckpt`` (a run folder or a ``.pt`` in one), else 0.5.
    A calibration computed for another checkpoint (the run was trained further or replaced) is an error."""
    from ..train.checkpoint import checkpoint_path, file_digest

    path = checkpoint_path(ckpt).parent / CALIBRATION_FILE
    if not path.is_file():
        return 0.5
    again = "delete it or rerun `smart calibrate`"
    try:
        data = json.loads(path.read_text())
        t = float(data["threshold"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataError(f"{path}: not a topology calibration ({type(exc).__name__}: {exc}); {again}") from None
    if not 0.0 < t < 1.0:
        raise DataError(f"{path}: threshold {t} is outside (0, 1); {again}")
    digest = data.get("checkpoint_sha256", "")
    if digest != file_digest(ckpt):
        raise DataError(
            f"{path}: computed for another checkpoint than {checkpoint_path(ckpt)} (sha256 "
            f"{digest[:12] or 'missing'}); rerun `smart calibrate` or pass --topology-threshold"
        )
    return t
