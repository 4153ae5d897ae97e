"""``smart train``: AdamW, linear warm-up + cosine decay, gradient clipping, checkpoints, exact resume,
fixed seeds, progress bar, metrics as JSON lines, periodic validation with the OpenLane-V2 evaluator,
and DDP under ``torchrun`` (gloo on CPU, nccl on GPU).

Determinism: the batch of step k is a function of (seed, k) only — frames are permuted per epoch with a
seeded generator and every step reseeds torch with seed + k — so a resumed run replays the same batches
and, from a checkpoint, continues with the same loss as an uninterrupted run.
"""

from __future__ import annotations

import json
import math
import os
import time
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch

from .config import get_config
from .data import collate, load_samples, rotate_180
from .errors import DataError, ModelConfigError
from .model.build import build


@dataclass(frozen=True)
class TrainConfig:
    model: str = "smart_tiny"
    overrides: dict = field(default_factory=dict)
    batch_size: int = 4
    lr: float = 5e-4
    backbone_lr_scale: float = 0.5
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    max_steps: int = 1000
    grad_clip: float = 1.0
    seed: int = 0
    log_every: int = 10
    val_every: int = 0  # 0: only at the end
    ckpt_every: int = 200
    split: str | None = "train"  # None: every frame
    val_split: str | None = "val"
    max_val_frames: int = 200
    rot180_prob: float = 0.0  # augmentation: each training sample turned half a turn with this probability
    stop_at: int | None = None  # end this run early (the schedule still spans max_steps); resume later
    max_minutes: float = 0.0  # wall-clock budget of this run (0: none); reaching it checkpoints and stops like stop_at


def load_train_config(path: str | Path, **cli) -> TrainConfig:
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: training pipeline not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f"{p}: malformed TOML ({exc})") from None
    model = data.get("model", {})
    train = dict(data.get("train", {}))
    for k in ("split", "val_split"):
        if train.get(k) in ("all", ""):
            train[k] = None
    known = {f.name for f in fields(TrainConfig)}
    bad = set(train) - known
    if bad:
        raise ModelConfigError(f"{p}: unknown [train] settings {sorted(bad)}")
    cfg = TrainConfig(model=model.get("config", "smart_tiny"), overrides=dict(model.get("overrides", {})), **train)
    cli = {k: v for k, v in cli.items() if v is not None}
    return TrainConfig(**{**asdict(cfg), **cli})


def lr_factor(step: int, warmup: int, total: int) -> float:
    if step < warmup:
        return (step + 1) / max(1, warmup)
    t = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1 + math.cos(math.pi * min(1.0, t)))


def batch_indices(step: int, n: int, batch_size: int, seed: int) -> list[int]:
    per_epoch = max(1, n // batch_size) if n >= batch_size else 1
    epoch, k = divmod(step, per_epoch)
    perm = np.random.default_rng(seed + 1009 * epoch).permutation(n)
    if n < batch_size:
        return perm.tolist()
    return perm[k * batch_size : (k + 1) * batch_size].tolist()


def _dist():
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    rank = torch.distributed.get_rank() if world > 1 else 0
    return rank, world


def make_optimizer(model, cfg: TrainConfig):
    backbone = [p for n, p in model.named_parameters() if n.startswith(("backbone.", "module.backbone."))]
    ids = {id(p) for p in backbone}
    rest = [p for p in model.parameters() if id(p) not in ids]
    groups = [{"params": rest, "lr": cfg.lr}]
    if backbone:
        groups.append({"params": backbone, "lr": cfg.lr * cfg.backbone_lr_scale})
    opt = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, cfg.warmup_steps, cfg.max_steps))
    return opt, sched


def save_checkpoint(path: Path, model, opt, sched, step: int, mcfg, tcfg: TrainConfig) -> None:
    state = {"model": (model.module if hasattr(model, "module") else model).state_dict(), "optimizer": opt.state_dict(),
             "scheduler": sched.state_dict(), "step": step, "model_config": mcfg.to_json(), "train_config": asdict(tcfg)}
    tmp = path.with_name(f".tmp-{path.name}")
    torch.save(state, tmp)
    os.replace(tmp, path)


def evaluate_samples(model, samples: list[dict], postprocess, batch_size: int = 8) -> dict:
    from .evaluation.evaluate import evaluate
    from .evaluation.io import lane_sets_from_mapping
    from .inference import batched_outputs, targets_as_gt

    preds, gts = {}, {}
    for batch, outputs in batched_outputs(model, samples, batch_size):
        preds.update(postprocess(outputs, batch["frame_ids"]))
        gts.update(targets_as_gt(batch))
    res = evaluate(lane_sets_from_mapping(gts, True, "val"), lane_sets_from_mapping(preds, False, "pred"))
    return {"DET_l": res.DET_l, "TOP_ll": res.TOP_ll, "DET_l_per_threshold": res.DET_l_per_threshold, "frames": res.n_frames}


def train(tcfg: TrainConfig, data_dir: str | Path, out: str | Path, resume: bool = False, splits_file: str | None = None,
          progress: bool = True, samples: list[dict] | None = None) -> dict:
    rank, world = _dist()
    out = Path(out)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    mcfg = get_config(tcfg.model, **tcfg.overrides)
    torch.manual_seed(tcfg.seed)
    model, criterion, postprocess = build(mcfg)
    if samples is None:
        samples = load_samples(data_dir, tcfg.split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines, splits_file)
    if not samples:
        raise DataError(f"{data_dir}: no frames in split {tcfg.split!r}")
    val = []
    if tcfg.val_split:
        splits_path = Path(splits_file) if splits_file else Path(data_dir) / "splits.json"
        if splits_path.is_file():
            val = load_samples(data_dir, tcfg.val_split, (mcfg.image_h, mcfg.image_w), mcfg.sd_max_polylines, splits_file)[: tcfg.max_val_frames]
        if not val and rank == 0:
            import sys

            print(f"no {tcfg.val_split!r} frames ({splits_path}): training without validation", file=sys.stderr)
    opt, sched = make_optimizer(model, tcfg)
    step = 0
    last = out / "last.pt"
    if resume and last.is_file():
        state = torch.load(last, map_location="cpu", weights_only=False)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        step = int(state["step"])
    if world > 1:
        model = torch.nn.parallel.DistributedDataParallel(model)
    model.train()
    metrics_path = out / "metrics.jsonl"
    log = open(metrics_path, "a") if rank == 0 else None
    bar = None
    if progress and rank == 0:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(TextColumn("train"), BarColumn(), MofNCompleteColumn(), TextColumn("loss {task.fields[loss]:.3f}"),
                       TextColumn("{task.fields[rate]:.1f} frames/s"), TimeRemainingColumn())
        task = bar.add_task("train", total=tcfg.max_steps, completed=step, loss=float("nan"), rate=0.0)
        bar.start()
    t0, frames_done, last_result = time.perf_counter(), 0, {}
    try:
        end = min(tcfg.max_steps, tcfg.stop_at or tcfg.max_steps)
        while step < end:
            idx = batch_indices(step, len(samples), tcfg.batch_size * world, tcfg.seed)
            idx = idx[rank::world]
            flips = np.random.default_rng((tcfg.seed, step)).random(len(idx)) < tcfg.rot180_prob
            batch = collate([rotate_180(samples[i]) if f else samples[i] for i, f in zip(idx, flips)])
            torch.manual_seed(tcfg.seed + step)
            outputs = model(batch)
            losses = criterion(outputs, batch["targets"])
            opt.zero_grad(set_to_none=True)
            losses["loss"].backward()
            gnorm = torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
            opt.step()
            sched.step()
            step += 1
            frames_done += len(idx) * world
            rate = frames_done / max(time.perf_counter() - t0, 1e-9)
            rec = {"step": step, "loss": float(losses["loss"].detach()), **{k: float(v) for k, v in losses.items() if k != "loss"},
                   "grad_norm": float(gnorm), "lr": sched.get_last_lr()[0], "frames_per_s": rate}
            last_result = rec
            if bar is not None:
                bar.update(task, advance=1, loss=rec["loss"], rate=rate)
            if log is not None and (step % tcfg.log_every == 0 or step == 1 or step == tcfg.max_steps):
                log.write(json.dumps(rec) + "\n")
                log.flush()
            out_of_time = bool(tcfg.max_minutes) and (time.perf_counter() - t0) / 60.0 >= tcfg.max_minutes
            if world > 1 and tcfg.max_minutes:  # every rank stops at the same step
                flag = torch.tensor([float(out_of_time)])
                torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
                out_of_time = bool(flag.item())
            if rank == 0 and (step % tcfg.ckpt_every == 0 or step == end or out_of_time):
                save_checkpoint(last, model, opt, sched, step, mcfg, tcfg)
            if rank == 0 and val and ((tcfg.val_every and step % tcfg.val_every == 0) or step == tcfg.max_steps):
                v = evaluate_samples(model.module if hasattr(model, "module") else model, val, postprocess)
                log.write(json.dumps({"step": step, "val": v}) + "\n")
                log.flush()
                last_result["val"] = v
            if out_of_time:
                if log is not None:
                    log.write(json.dumps({"step": step, "stopped": f"max_minutes {tcfg.max_minutes} reached"}) + "\n")
                break
    finally:
        if bar is not None:
            bar.stop()
        if log is not None:
            log.close()
    if world > 1:
        torch.distributed.barrier()
    return last_result


def load_model(ckpt: str | Path):
    p = Path(ckpt)
    if p.is_dir():
        p = p / "last.pt"
    if not p.is_file():
        raise DataError(f"{p}: checkpoint not found")
    state = torch.load(p, map_location="cpu", weights_only=False)
    cfg_d = dict(state["model_config"])
    name = cfg_d.pop("name")
    mcfg = get_config(name, **cfg_d)
    model, _, postprocess = build(mcfg)
    model.load_state_dict(state["model"])
    model.eval()
    return model, mcfg, postprocess
