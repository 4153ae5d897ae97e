"""Where the model runs and in what precision: ``--device auto|cpu|cuda|cuda:N``, ``--precision fp32|bf16|fp16``.

``auto`` picks CUDA when present (the local rank's GPU under torchrun), else the CPU. Mixed precision is
``torch.autocast`` on the forward pass and the loss; fp16 adds a ``GradScaler`` (bf16 needs none). fp32 stays
the default; on CUDA, TF32 matrix products are allowed (``torch.backends.cuda.matmul.allow_tf32``).
"""

from __future__ import annotations

import contextlib
import os
from typing import Any, TypeVar, cast

import torch

from ..errors import ModelConfigError

T = TypeVar("T")

PRECISIONS = {"fp32": None, "bf16": torch.bfloat16, "fp16": torch.float16}


def resolve_device(spec: str = "auto", local_rank: int | None = None) -> torch.device:
    spec = (spec or "auto").strip().lower()
    if local_rank is None:
        local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if spec == "auto":
        spec = "cuda" if torch.cuda.is_available() else "cpu"
    if spec == "cpu":
        return torch.device("cpu")
    if spec == "cuda" or spec.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise ModelConfigError(
                f"--device {spec}: CUDA is not available on this machine (torch "
                f"{torch.__version__}); use --device cpu or --device auto"
            )
        tail = spec[5:]
        if spec != "cuda" and not tail.isdigit():
            raise ModelConfigError(f"--device {spec!r}: use auto, cpu, cuda or cuda:N")
        index = local_rank if spec == "cuda" else int(tail)
        if not 0 <= index < torch.cuda.device_count():
            raise ModelConfigError(f"--device {spec}: this machine has {torch.cuda.device_count()} CUDA devices")
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True
        return torch.device("cuda", index)
    raise ModelConfigError(f"--device {spec!r}: use auto, cpu, cuda or cuda:N")


def check_precision(precision: str) -> str:
    if precision not in PRECISIONS:
        raise ModelConfigError(f"precision {precision!r}: use one of {sorted(PRECISIONS)}")
    return precision


def autocast(device: torch.device, precision: str) -> contextlib.AbstractContextManager[Any]:
    """The forward/loss context for ``precision`` (a no-op for fp32)."""
    dtype = PRECISIONS[check_precision(precision)]
    if dtype is None:
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=dtype)


def grad_scaler(device: torch.device, precision: str) -> torch.amp.GradScaler:
    """A GradScaler that is active for fp16 only (disabled scalers pass losses and steps through unchanged)."""
    return torch.amp.GradScaler(device.type, enabled=check_precision(precision) == "fp16")


def as_float32(obj: T) -> T:
    """Floating tensors of (nested) model outputs in float32: mixed precision stops at the model's output. The
    result has the structure (and so the type) of ``obj``."""
    if torch.is_tensor(obj):
        return cast(T, obj.float() if obj.is_floating_point() else obj)
    if isinstance(obj, dict):
        return cast(T, {k: as_float32(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return cast(T, [as_float32(v) for v in obj])
    return obj


def to_device(obj: T, device: torch.device, non_blocking: bool = True) -> T:
    """Tensors in nested dicts / lists moved to ``device`` (strings and numbers unchanged); the result has the
    structure (and so the type) of ``obj``."""
    if isinstance(obj, torch.Tensor):
        return cast(T, obj.to(device, non_blocking=non_blocking and device.type == "cuda"))
    if isinstance(obj, dict):
        return cast(T, {k: to_device(v, device, non_blocking) for k, v in obj.items()})
    if isinstance(obj, list):
        return cast(T, [to_device(v, device, non_blocking) for v in obj])
    return obj
