"""The learning-rate schedule: linear warm-up over ``warmup`` optimiser steps, then cosine decay to 0.

``schedule = "steps"``: the cosine runs over ``max_steps`` (deterministic: the lr of step k is a function of k).
``schedule = "budget"``: the cosine runs over the time budget ``max_minutes`` (``BudgetClock``), so a run stopped
by its budget ends annealed however fast the machine is; the lr then depends on the measured time. The budget is
wall-clock time (``budget_clock = "wall"``) or the training process's CPU time (``"cpu"``: on a shared machine a
one-thread run gets the same number of steps however many other jobs run beside it).
"""

from __future__ import annotations

import math
import time

import torch


def lr_factor(step: int, warmup: int, total: int) -> float:
    if step < warmup:
        return (step + 1) / max(1, warmup)
    t = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1 + math.cos(math.pi * min(1.0, t)))


BUDGET_CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


class BudgetClock:
    """Training time of a run in seconds, carried over resumes (``offset_s`` from the checkpoint): wall-clock time,
    or with ``kind = "cpu"`` the CPU time of this process (all its threads)."""

    def __init__(self, budget_min: float, offset_s: float = 0.0, kind: str = "wall") -> None:
        self._now = BUDGET_CLOCKS[kind]
        self.budget_s, self.offset_s, self._t0 = budget_min * 60.0, offset_s, self._now()

    def elapsed_s(self) -> float:
        return self.offset_s + self._now() - self._t0

    def fraction(self) -> float:
        return min(1.0, self.elapsed_s() / self.budget_s) if self.budget_s > 0 else 0.0


def budget_lr_factor(step: int, warmup: int, fraction: float) -> float:
    """Warm-up over steps, cosine over the fraction of the time budget spent."""
    return min(1.0, (step + 1) / max(1, warmup)) * 0.5 * (1 + math.cos(math.pi * min(1.0, fraction)))


def make_optimizer(
    model: torch.nn.Module,
    lr: float,
    backbone_lr_scale: float,
    weight_decay: float,
    warmup_steps: int,
    max_steps: int,
    clock: BudgetClock | None = None,
) -> tuple[torch.optim.AdamW, torch.optim.lr_scheduler.LambdaLR]:
    """AdamW with the backbone at ``lr × backbone_lr_scale``, and the warm-up + cosine schedule (over steps, or over
    the time budget when ``clock`` is given)."""
    backbone = [p for n, p in model.named_parameters() if n.startswith(("backbone.", "module.backbone."))]
    ids = {id(p) for p in backbone}
    rest = [p for p in model.parameters() if id(p) not in ids]
    groups = [{"params": rest, "lr": lr}]
    if backbone:
        groups.append({"params": backbone, "lr": lr * backbone_lr_scale})
    opt = torch.optim.AdamW(groups, lr=lr, weight_decay=weight_decay)
    if clock is None:
        sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, warmup_steps, max_steps))
    else:
        sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: budget_lr_factor(s, warmup_steps, clock.fraction()))
    return opt, sched
