"""The learning-rate schedule: linear warm-up over ``warmup`` optimiser steps, then cosine decay to 0 at ``total``."""

from __future__ import annotations

import math

import torch


def lr_factor(step: int, warmup: int, total: int) -> float:
    if step < warmup:
        return (step + 1) / max(1, warmup)
    t = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1 + math.cos(math.pi * min(1.0, t)))


def make_optimizer(model, lr: float, backbone_lr_scale: float, weight_decay: float, warmup_steps: int,
                   max_steps: int):
    """AdamW with the backbone at ``lr × backbone_lr_scale``, and the warm-up + cosine schedule."""
    backbone = [p for n, p in model.named_parameters() if n.startswith(("backbone.", "module.backbone."))]
    ids = {id(p) for p in backbone}
    rest = [p for p in model.parameters() if id(p) not in ids]
    groups = [{"params": rest, "lr": lr}]
    if backbone:
        groups.append({"params": backbone, "lr": lr * backbone_lr_scale})
    opt = torch.optim.AdamW(groups, lr=lr, weight_decay=weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, warmup_steps, max_steps))
    return opt, sched
