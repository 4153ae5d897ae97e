"""The training pipeline TOML: ``[model]`` names a configuration and its overrides, ``[train]`` the run,
``[predict]`` how the model's outputs become lane graphs (``predict_config``; stored in the checkpoint).

Every key is checked: an unknown section or key is an error that lists the known ones, a value of the wrong
type or out of range is an error naming the key (TOML booleans only: ``"no"`` is not false).
"""

from __future__ import annotations

import tomllib
import typing
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ..errors import DataError, ModelConfigError
from ..inference.predict_config import PredictConfig
from .device import PRECISIONS
from .schedule import BUDGET_CLOCKS


@dataclass(frozen=True)
class TrainConfig:
    model: str = "smart_tiny"
    overrides: dict = field(default_factory=dict)
    batch_size: int = 4  # per rank and micro-batch
    accumulate: int = 1  # micro-batches per optimiser step (gradient accumulation)
    lr: float = 5e-4
    backbone_lr_scale: float = 0.5
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    max_steps: int = 1000  # optimiser steps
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
    max_minutes: float = 0.0  # training-time budget, summed over resumes (0: none); reaching it checkpoints and stops
    schedule: str = "steps"  # steps: cosine over max_steps | budget: cosine over max_minutes (needs max_minutes)
    budget_clock: str = "wall"  # what max_minutes counts: wall (elapsed time) | cpu (this process's CPU time)
    device: str = "auto"  # auto | cpu | cuda | cuda:N
    precision: str = "fp32"  # fp32 | bf16 | fp16
    num_workers: int = -1  # data-loader worker processes (-1: from the cores, see batch_stream.default_workers)
    prefetch: int = 2  # batches in flight per worker
    shuffle_groups: int = 8  # row groups whose rows are shuffled together (block shuffle window)
    cache_samples: int = 0  # encoded samples kept per loader worker (0: none; for runs over a handful of frames)
    tensorboard: bool = True  # also write training, validation and the learning rate to RUN/tb/ (TensorBoard)
    init_weights: str | None = None  # start from this checkpoint's weights (fine-tuning; fresh optimiser and schedule)
    predict: PredictConfig = field(default_factory=PredictConfig)  # [predict]: applied at validation and later

    def __post_init__(self) -> None:
        positive = (
            "batch_size",
            "accumulate",
            "max_steps",
            "log_every",
            "ckpt_every",
            "max_val_frames",
            "prefetch",
            "shuffle_groups",
        )
        for name in positive:
            if getattr(self, name) < 1:
                raise ModelConfigError(f"[train] {name} must be ≥ 1, got {getattr(self, name)}")
        for name in ("warmup_steps", "val_every", "max_minutes", "lr", "weight_decay", "grad_clip"):
            if getattr(self, name) < 0:
                raise ModelConfigError(f"[train] {name} must be ≥ 0, got {getattr(self, name)}")
        if not 0.0 <= self.rot180_prob <= 1.0:
            raise ModelConfigError(f"[train] rot180_prob must lie in [0, 1], got {self.rot180_prob}")
        if self.precision not in PRECISIONS:
            raise ModelConfigError(f"[train] precision {self.precision!r}: use one of {sorted(PRECISIONS)}")
        if self.schedule not in ("steps", "budget") or (self.schedule == "budget" and not self.max_minutes):
            raise ModelConfigError(f"[train] schedule {self.schedule!r}: use 'steps', or 'budget' with max_minutes > 0")
        if self.budget_clock not in BUDGET_CLOCKS:
            raise ModelConfigError(f"[train] budget_clock {self.budget_clock!r}: use one of {sorted(BUDGET_CLOCKS)}")
        if self.cache_samples < 0:
            raise ModelConfigError(f"[train] cache_samples must be ≥ 0, got {self.cache_samples}")
        if self.num_workers < -1:
            raise ModelConfigError(f"[train] num_workers must be ≥ 0 (or -1 for automatic), got {self.num_workers}")


_TYPES = typing.get_type_hints(TrainConfig)


def _check_type(where: str, key: str, value: object, hint: Any) -> object:  # hint: a type or a typing form
    allowed = typing.get_args(hint) or (hint,)
    if value is None and type(None) in allowed:
        return value
    if float in allowed and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if dict in allowed or typing.get_origin(hint) is dict:
        if isinstance(value, dict):
            return value
    else:
        types = [t for t in allowed if t is not type(None)]
        if any(isinstance(value, t) and not (isinstance(value, bool) and t is int) for t in types):
            return value
    names = " or ".join(t.__name__ for t in allowed if t is not type(None))
    raise ModelConfigError(f"{where}: [train] {key} must be {names}, got {value!r}")


def load_train_config(path: str | Path, **cli: Any) -> TrainConfig:  # cli: command-line settings
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: training pipeline not found")
    try:
        data = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{p}: malformed TOML ({exc})") from None
    bad_sections = set(data) - {"model", "train", "predict"}
    if bad_sections:
        raise ModelConfigError(f"{p}: unknown sections {sorted(bad_sections)}; known: ['model', 'predict', 'train']")
    model = data.get("model", {})
    bad_model = set(model) - {"config", "overrides"}
    if bad_model:
        raise ModelConfigError(f"{p}: unknown [model] keys {sorted(bad_model)}; known: ['config', 'overrides']")
    train = dict(data.get("train", {}))
    for k in ("split", "val_split"):
        if train.get(k) in ("all", ""):
            train[k] = None
    known = {f.name for f in fields(TrainConfig)} - {"model", "overrides", "predict"}
    bad = set(train) - known
    if bad:
        raise ModelConfigError(f"{p}: unknown [train] settings {sorted(bad)}; known: {sorted(known)}")
    train = {k: _check_type(str(p), k, v, _TYPES[k]) for k, v in train.items()}
    name = model.get("config", "smart_tiny")
    if not isinstance(name, str):
        raise ModelConfigError(f"{p}: [model] config must be a configuration name, got {name!r}")
    overrides = model.get("overrides", {})
    if not isinstance(overrides, dict):
        raise ModelConfigError(f"{p}: [model.overrides] must be a table")
    section = data.get("predict", {})
    if not isinstance(section, dict):
        raise ModelConfigError(f"{p}: [predict] must be a table")
    try:
        predict = PredictConfig.from_dict(section)
    except ModelConfigError as exc:
        raise ModelConfigError(f"{p}: {exc}") from None
    cfg = TrainConfig(model=name, overrides=dict(overrides), predict=predict, **train)
    cli = {k: v for k, v in cli.items() if v is not None}
    return replace(cfg, **cli)
