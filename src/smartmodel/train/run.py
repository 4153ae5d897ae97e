"""``smart train``: the run around the engine — devices and DDP, the streamed data, resume, the wall-clock
budget, progress, metrics as JSON lines, checkpoints and periodic validation with the OpenLane-V2 evaluator.

The run folder holds ``last.pt`` and ``metrics.jsonl`` (and, after ``smart calibrate``,
``topology_calibration.json``). Training into a folder that already holds a run needs ``resume`` (which needs its
checkpoint) or ``overwrite`` (which deletes only those files). A resumed run first cuts ``metrics.jsonl`` back to
the checkpoint's step, so a run stopped at any step and resumed leaves the same log as an uninterrupted one.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from smartdata import ctrl_c_latch
from smartdata.atomic import atomic_write_text
from smartdata.storage.location import as_location

from ..config import ModelConfig, get_config
from ..data.batch_plans import ShuffledPlan
from ..data.batch_stream import (
    BatchStream,
    CheckedLoader,
    EncodeSettings,
    default_workers,
    inference_loader,
    make_loader,
)
from ..data.imagery_registration import RUN_FILE, provenance
from ..data.shard_index import RowGroupIndex
from ..errors import DataError
from .checkpoint import LAST, checkpoint_path, load_checkpoint, save_checkpoint
from .device import check_precision, grad_scaler, resolve_device
from .distributed import DistContext, any_rank, barrier, init_distributed
from .engine import evaluate, train_one_step
from .init_weights import INIT_FILE, load_init_weights
from .run_lock import holds_run_lock
from .schedule import BudgetClock, make_optimizer
from .tensorboard_log import TB_DIR, TensorBoardLog
from .train_config import TrainConfig
from .train_config import load_train_config as load_train_config  # re-exported for callers

if TYPE_CHECKING:  # rich is imported when a bar is shown
    from rich.progress import Progress, TaskID

METRICS = "metrics.jsonl"
RUN_FILES = (LAST, METRICS, "topology_calibration.json", INIT_FILE)


def prepare_run_folder(out: Path, resume: bool, overwrite: bool, ctx: DistContext) -> None:
    """Refuse to mix two runs in one folder; ``overwrite`` deletes only the files a run writes."""
    if resume and overwrite:
        raise DataError("--resume and --overwrite exclude each other: continue the run or start it over")
    if resume:
        if not (out / LAST).is_file():
            raise DataError(f"{out / LAST}: no checkpoint to resume from (drop --resume to start a new run)")
        return
    present = [n for n in RUN_FILES if (out / n).exists()]
    if present and not overwrite:
        raise DataError(
            f"{out}: already holds a run ({', '.join(present)}); pass --resume to continue it, "
            "--overwrite to start it over, or choose another --out"
        )
    barrier(ctx)  # every rank has looked before rank 0 deletes anything
    if ctx.is_main:
        out.mkdir(parents=True, exist_ok=True)
        for n in present:
            (out / n).unlink()
        shutil.rmtree(out / TB_DIR, ignore_errors=True)  # the old run's TensorBoard events
        for tmp in out.glob(".tmp-*"):
            tmp.unlink()


class MetricsLog:
    """``metrics.jsonl``, written by rank 0 only, one JSON object a line, flushed at once; with ``tensorboard``
    the same records also go to ``RUN/tb/`` (``tensorboard_log``)."""

    def __init__(self, path: Path, enabled: bool, tensorboard: bool = False) -> None:
        self.path = path
        self._fh = open(path, "a") if enabled else None
        self._tb = TensorBoardLog(path.parent, enabled and tensorboard)

    def write(self, rec: dict) -> None:
        if self._fh is not None:
            self._fh.write(json.dumps(rec) + "\n")
            self._fh.flush()
        self._tb.write(rec)

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
        self._tb.close()

    @staticmethod
    def cut(path: Path, step: int) -> None:
        """Drop the lines of steps after ``step`` (written after the checkpoint that a resume restarts from)."""
        if not path.is_file():
            return
        keep = [
            line for line in path.read_text().splitlines() if line.strip() and json.loads(line).get("step", 0) <= step
        ]
        atomic_write_text(path, "".join(line + "\n" for line in keep))


@dataclass
class RunParts:
    """Everything a run trains with, on its device, restored from the checkpoint when resuming."""

    mcfg: ModelConfig
    core: torch.nn.Module  # the model itself (validation, checkpoints)
    model: torch.nn.Module  # the model, or its DDP wrapper (training steps)
    criterion: torch.nn.Module
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LRScheduler
    scaler: torch.amp.GradScaler
    step: int  # optimiser steps already taken
    clock: BudgetClock  # training time of the run, carried over resumes


def build_run(tcfg: TrainConfig, device: torch.device, ctx: DistContext, out: Path, resume: bool) -> RunParts:
    from ..model.build import build

    mcfg = get_config(tcfg.model, **tcfg.overrides)
    torch.manual_seed(tcfg.seed)
    core, criterion, _ = build(mcfg)
    core.to(device)
    state = load_checkpoint(out) if resume else {}
    clock = BudgetClock(tcfg.max_minutes, float(state.get("elapsed_s", 0.0)), tcfg.budget_clock)
    opt, sched = make_optimizer(
        core,
        tcfg.lr,
        tcfg.backbone_lr_scale,
        tcfg.weight_decay,
        tcfg.warmup_steps,
        tcfg.max_steps,
        clock if tcfg.schedule == "budget" else None,
    )
    scaler = grad_scaler(device, tcfg.precision)
    step = 0
    if resume:
        core.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        if state.get("scaler"):
            scaler.load_state_dict(state["scaler"])
        step = int(state["step"])
    elif tcfg.init_weights:
        record = load_init_weights(core, tcfg.init_weights, f"{mcfg.name} / {mcfg.modality}")
        if ctx.is_main:
            atomic_write_text(out / INIT_FILE, json.dumps(record, indent=1) + "\n")
    model: torch.nn.Module = core
    if ctx.enabled:
        model = torch.nn.parallel.DistributedDataParallel(
            core, device_ids=[device.index] if device.type == "cuda" else None
        )
    model.train()
    return RunParts(mcfg, core, model, criterion, opt, sched, scaler, step, clock)


def _progress(total: int, start: int) -> tuple[Progress, TaskID]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn("train"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("loss {task.fields[loss]:.3f}"),
        TextColumn("{task.fields[rate]:.1f} frames/s"),
        TimeRemainingColumn(),
    )
    task = bar.add_task("train", total=total, completed=start, loss=float("nan"), rate=0.0)
    bar.start()
    return bar, task


@holds_run_lock  # one trainer per run folder (run.lock): a second one stops before touching it
def train(
    tcfg: TrainConfig,
    data_dir: str | Path,
    out: str | Path,
    resume: bool = False,
    overwrite: bool = False,
    splits_file: str | None = None,
    progress: bool = True,
    frame_ids: set[str] | None = None,
) -> dict:
    """Train ``tcfg`` on ``data_dir`` into the run folder ``out``; returns the last logged record.
    ``frame_ids`` narrows the training split to those frames (tests, overfitting checks)."""
    check_precision(tcfg.precision)
    device = resolve_device(tcfg.device)
    ctx = init_distributed(device.type)
    out = Path(out)
    if tcfg.init_weights and not resume and checkpoint_path(tcfg.init_weights).resolve() == (out / LAST).resolve():
        raise DataError(
            f"{out}: [train] init_weights names this run's own checkpoint; pass --resume to continue it, or train "
            "the fine-tuned run into another --out"
        )
    prepare_run_folder(out, resume, overwrite, ctx)
    run = build_run(tcfg, device, ctx, out, resume)
    enc = EncodeSettings.for_model(run.mcfg, data_dir)  # the dataset's registration.json, if it has one
    if ctx.is_main:  # provenance: what the training crops were corrected by (the model does not carry it)
        atomic_write_text(out / RUN_FILE, json.dumps(provenance(enc.correction, data_dir), indent=1) + "\n")
    index = RowGroupIndex.build(data_dir, tcfg.split, splits_file, frame_ids)
    if index.num_rows == 0:
        raise DataError(f"{data_dir}: no frames in split {tcfg.split!r}")
    val_loader = _validation_loader(tcfg, data_dir, splits_file, run.mcfg, ctx)
    if resume and ctx.is_main:
        MetricsLog.cut(out / METRICS, run.step)
    step, end, acc = run.step, min(tcfg.max_steps, tcfg.stop_at or tcfg.max_steps), tcfg.accumulate
    plan = ShuffledPlan(index, tcfg.batch_size, tcfg.seed, ctx.rank, ctx.world_size, tcfg.shuffle_groups)
    steps = range(step * acc, max(step, end) * acc)
    stream = BatchStream(
        index,
        plan,
        steps,
        enc,
        rot180_prob=tcfg.rot180_prob,
        seed=tcfg.seed,
        rank=ctx.rank,
        cache_samples=tcfg.cache_samples,
    )
    workers = default_workers() if tcfg.num_workers < 0 else tcfg.num_workers
    batches = iter(make_loader(stream, workers, tcfg.prefetch, pin_memory=device.type == "cuda"))
    log = MetricsLog(out / METRICS, ctx.is_main, tcfg.tensorboard)
    bar, task = _progress(tcfg.max_steps, step) if progress and ctx.is_main else (None, None)
    t0, frames_done, wait_s, last = time.perf_counter(), 0, 0.0, {}
    try:
        while step < end:
            ctrl_c_latch.raise_if_received()  # a step (and its checkpoint) never follows a Ctrl-C
            t_wait = time.perf_counter()
            micro = [next(batches) for _ in range(acc)]
            wait_s += time.perf_counter() - t_wait
            res = train_one_step(
                run.model,
                run.criterion,
                run.opt,
                run.sched,
                run.scaler,
                micro,
                device=device,
                precision=tcfg.precision,
                grad_clip=tcfg.grad_clip,
                seed=tcfg.seed,
                step=step,
            )
            step += 1
            frames_done += sum(len(b["frame_ids"]) for b in micro) * ctx.world_size
            elapsed = max(time.perf_counter() - t0, 1e-9)
            last = {"step": step, **res, "frames_per_s": frames_done / elapsed, "data_wait_frac": wait_s / elapsed}
            if bar is not None and task is not None:
                bar.update(task, advance=1, loss=last["loss"], rate=last["frames_per_s"])
            if step % tcfg.log_every == 0 or step == 1 or step == tcfg.max_steps:
                log.write(last)
            out_of_time = bool(tcfg.max_minutes) and any_rank(run.clock.fraction() >= 1.0, ctx, device)
            if ctx.is_main and (step % tcfg.ckpt_every == 0 or step == end or out_of_time):
                save_checkpoint(
                    out / LAST,
                    model=run.model,
                    opt=run.opt,
                    sched=run.sched,
                    scaler=run.scaler,
                    step=step,
                    mcfg=run.mcfg,
                    tcfg=tcfg,
                    elapsed_s=run.clock.elapsed_s(),
                )
            if val_loader is not None and ((tcfg.val_every and step % tcfg.val_every == 0) or step == tcfg.max_steps):
                if ctx.is_main:
                    last["val"] = evaluate(run.core, val_loader, device, tcfg.precision, tcfg.predict)
                    log.write({"step": step, "val": last["val"]})
                barrier(ctx)
            if out_of_time:
                log.write({"step": step, "stopped": f"max_minutes {tcfg.max_minutes} reached"})
                break
    finally:
        if bar is not None:
            bar.stop()
        log.close()
    barrier(ctx)
    return last


def _validation_loader(
    tcfg: TrainConfig, data_dir: str | Path, splits_file: str | Path | None, mcfg: ModelConfig, ctx: DistContext
) -> CheckedLoader | None:
    """The first ``max_val_frames`` frames of the validation split (a DataLoader: iterated again at every pass)."""
    if not tcfg.val_split:
        return None
    splits_path = as_location(splits_file, "--splits") if splits_file else as_location(data_dir) / "splits.json"
    loader, n = (None, 0)
    if splits_path.is_file():
        workers = 0 if tcfg.num_workers == 0 else None
        loader, n = inference_loader(
            data_dir, tcfg.val_split, splits_file, mcfg, 8, workers, prefetch=tcfg.prefetch, limit=tcfg.max_val_frames
        )
    if n == 0:
        if ctx.is_main:
            import sys

            print(f"no {tcfg.val_split!r} frames ({splits_path}): training without validation", file=sys.stderr)
        return None
    return loader
