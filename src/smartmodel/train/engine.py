"""The training engine, after DETR's ``engine.py``: ``train_one_step`` (one optimiser step over ``accumulate``
micro-batches, mixed precision, gradient clipping) and ``evaluate`` (DET_l / TOP_ll of a model on a loader).

Determinism: before micro-batch m (m = step × accumulate + a) torch is reseeded with ``seed + m``, so dropout and
any other randomness of step k depend on (seed, k) only, and a resumed run repeats the uninterrupted one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Sequence

import torch

from ..data.contracts import Batch
from ..inference.model_outputs import batched_outputs, prediction_lane_sets, target_lane_sets
from ..inference.predict_config import PLAIN, PredictConfig
from .device import as_float32, autocast, to_device


def train_one_step(
    model: torch.nn.Module,
    criterion: torch.nn.Module,
    opt: torch.optim.Optimizer,
    sched: torch.optim.lr_scheduler.LRScheduler,
    scaler: torch.amp.GradScaler,
    micro_batches: Sequence[Batch],
    *,
    device: torch.device,
    precision: str,
    grad_clip: float,
    seed: int,
    step: int,
) -> dict:
    """One optimiser step; returns the mean losses over the micro-batches, the gradient norm and the lr used."""
    opt.zero_grad(set_to_none=True)
    totals: dict[str, float] = {}
    n = len(micro_batches)
    for a, batch in enumerate(micro_batches):
        torch.manual_seed(seed + step * n + a)
        batch = to_device(batch, device)
        # DDP's no_sync(): no gradient all-reduce on this micro-batch
        no_sync: Callable[[], contextlib.AbstractContextManager[object]] | None = getattr(model, "no_sync", None)
        with no_sync() if no_sync is not None and a != n - 1 else contextlib.nullcontext():
            with autocast(device, precision):
                outputs = model(batch)
            losses = criterion(as_float32(outputs), batch["targets"])  # matching and losses in fp32
            scaler.scale(losses["loss"] / n).backward()
        for k, v in losses.items():
            totals[k] = totals.get(k, 0.0) + float(v.detach()) / n
    scaler.unscale_(opt)
    gnorm = torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
    lr = sched.get_last_lr()[0]
    scaler.step(opt)
    scaler.update()
    sched.step()
    return {**totals, "grad_norm": float(gnorm), "lr": lr}


def evaluate(
    model: torch.nn.Module,
    batches: Iterable[Batch],
    device: torch.device,
    precision: str = "fp32",
    settings: PredictConfig = PLAIN,
) -> dict:
    """DET_l / TOP_ll of the model's predictions against the batches' own targets (arrays straight into the
    evaluator: no JSON round trip), post-processed by ``settings`` (junction connectors, border snap; the
    topology threshold stays 0.5: a run is calibrated after training)."""
    from ..evaluation.evaluate import evaluate as evaluate_sets

    connectors = settings.connectors()
    preds, gts = {}, {}
    for batch, outputs in batched_outputs(model, batches, device, precision):
        preds.update(prediction_lane_sets(outputs, batch["frame_ids"], 0.5, connectors, settings.border_snap_m))
        gts.update(target_lane_sets(batch))
    if not gts:
        return {"frames": 0}
    res = evaluate_sets(gts, preds)
    return {
        "DET_l": res.DET_l,
        "TOP_ll": res.TOP_ll,
        "DET_l_per_threshold": res.DET_l_per_threshold,
        "frames": res.n_frames,
    }
