"""A value computed from parameters alone (no input), kept between inference calls.

``ParameterCache.get(params, compute)`` returns ``compute()``, reusing the last result while no parameter changed:
the key is each parameter's storage, version counter (bumped by optimiser steps and ``load_state_dict``), dtype and
device, plus the autocast state. With autograd on (training) it always recomputes, so gradients flow as usual.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

import torch

T = TypeVar("T")


class ParameterCache(Generic[T]):
    def __init__(self) -> None:
        self._entry: tuple[tuple[object, ...], T] | None = None  # (key, value)

    def get(self, params: list[torch.Tensor], compute: Callable[[], T]) -> T:
        if torch.is_grad_enabled():
            return compute()
        try:
            key: tuple[object, ...] = tuple((p.data_ptr(), p._version, p.dtype, p.device) for p in params)
        except RuntimeError:  # inference tensors (parameters created under inference_mode) have no version counter
            return compute()
        device_type = params[0].device.type
        if torch.is_autocast_enabled(device_type):
            key += (torch.get_autocast_dtype(device_type),)
        entry = self._entry
        if entry is None or key != entry[0]:
            entry = self._entry = (key, compute())
        return entry[1]
