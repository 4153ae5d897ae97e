"""Running build tasks: a local process pool (default) or a Ray cluster (the ``ray`` extra), same tasks.

Both call ``run_task`` per task and report each finished record to ``on_done`` as it arrives, so the
progress bar advances and memory stays bounded (a worker holds one task's rows at a time).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable

from .. import ctrl_c_latch
from ..errors import ConfigError
from .task import TaskSpec, run_task


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover
        return max(1, os.cpu_count() or 1)


def run_local(specs: list[TaskSpec], workers: int, on_done: Callable[[dict], None]) -> None:
    if workers <= 1 or len(specs) <= 1:
        for s in specs:
            ctrl_c_latch.raise_if_received()
            on_done(run_task(s))
        return
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_task, s) for s in specs]
        try:
            for f in as_completed(futures):
                ctrl_c_latch.raise_if_received()
                on_done(f.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def run_ray(specs: list[TaskSpec], workers: int, on_done: Callable[[dict], None]) -> None:
    try:
        import ray
    except ImportError:
        raise ConfigError("--executor ray needs the ray extra: pip install 'smart[ray]'") from None
    started_here = False
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers or default_workers(), include_dashboard=False, log_to_driver=False)
        started_here = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=2)(run_task)
        pending = [remote.remote(s) for s in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                on_done(ray.get(ref))
    finally:
        if started_here:
            ray.shutdown()


EXECUTORS = {"local": run_local, "ray": run_ray}
