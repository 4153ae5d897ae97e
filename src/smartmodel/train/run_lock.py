"""One trainer per run folder: ``run.lock`` (``smartdata.folder_lock``) held for the whole of ``train``.

A second ``smart train`` into a folder whose training still runs, ``--overwrite`` or ``--resume`` included, stops
before it reads or deletes anything, with one line naming the owner (pid, host, start time). A trainer that died
(kill -9, a lost machine on a shared filesystem with locks) holds nothing, so its folder can be resumed at once.
Under torchrun only rank 0 takes the lock; the other ranks write nothing of the folder's.
"""

from __future__ import annotations

import functools
import inspect
import os
from collections.abc import Callable
from pathlib import Path
from typing import ParamSpec, TypeVar

from smartdata.errors import FolderBusyError
from smartdata.folder_lock import FolderLock

from ..errors import SmartModelError

P = ParamSpec("P")
R = TypeVar("R")

LOCK = "run.lock"


class RunFolderBusyError(SmartModelError):
    """Another live training run holds the run folder's lock."""


def run_lock(out: str | Path) -> FolderLock:
    return FolderLock(out, LOCK, "a training run")


def holds_run_lock(train_fn: Callable[P, R]) -> Callable[P, R]:
    """Decorate ``train(tcfg, data_dir, out, …)``: take ``<out>/run.lock`` first, release it however train ends."""
    signature = inspect.signature(train_fn)

    @functools.wraps(train_fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        if int(os.environ.get("RANK", "0")) != 0:
            return train_fn(*args, **kwargs)
        out = signature.bind(*args, **kwargs).arguments["out"]
        lock = run_lock(out)
        try:
            lock.acquire()
        except FolderBusyError as exc:
            raise RunFolderBusyError(str(exc)) from None
        try:
            return train_fn(*args, **kwargs)
        finally:
            lock.release()

    return wrapper
