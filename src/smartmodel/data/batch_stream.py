"""Batches streamed from the shards through a ``torch.utils.data.DataLoader``, never the whole dataset in memory.

``BatchStream`` is an ``IterableDataset`` that yields whole batches (``contracts.Batch`` plus ``"step"``) for a
range of steps of a plan (``batch_plans``). Data-loader worker w of n makes the batches of steps
``start + w, start + w + n, …``, and the DataLoader hands them out round-robin, so the order (and every batch)
is the same with 0, 1 or 8 workers. A worker reads a row group once (only the columns the model needs) and keeps
the last ``cache_groups`` of them: memory is bounded by ``workers × cache_groups`` row groups, not by the number
of frames. JPEG decoding, SD encoding and the SD proposals all run in the workers. Shards on an object store are
read ahead: while a worker decodes step k, ``READ_AHEAD_THREADS`` threads fetch the row groups of its next
``READ_AHEAD_STEPS`` steps (``row_group_reader.py``); the batches are the same as from a local copy.
"""

from __future__ import annotations

import multiprocessing.queues
import os
import sys
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

from smartdata.registration.crop_correction import CropCorrection
from smartdata.storage.object_path import ObjectPath

from ..errors import DataError
from .contracts import StepBatch
from .imagery_registration import crop_correction
from .row_group_reader import RowGroupReader
from .samples import COLUMNS, collate, encode_row, rotate_180
from .shard_index import RowGroupIndex, RowRef

if TYPE_CHECKING:  # the plans are imported where they are made
    from ..config import ModelConfig
    from .batch_plans import SequentialPlan, ShuffledPlan


@dataclass(frozen=True)
class EncodeSettings:
    image_hw: tuple[int, int]
    max_polylines: int
    num_points: int = 11
    dense_hw: tuple[int, int] | None = None  # grid of the dense lane targets (None: the model has no dense heads)
    correction: CropCorrection = field(default_factory=CropCorrection)  # crops moved onto the HD map first

    @classmethod
    def for_model(cls, mcfg: ModelConfig, data_dir: str | Path | None = None) -> EncodeSettings:
        """The model's input sizes, and the imagery correction of the dataset ``data_dir`` (``crop_correction``)."""
        return cls(
            (mcfg.image_h, mcfg.image_w),
            mcfg.sd_max_polylines,
            mcfg.num_points,
            mcfg.dense_hw,
            crop_correction(mcfg, data_dir),
        )


READ_AHEAD_STEPS = 2  # steps of a worker whose row groups are fetched ahead (shards on an object store)
READ_AHEAD_THREADS = 4


class BatchStream(IterableDataset):
    def __init__(
        self,
        index: RowGroupIndex,
        plan: ShuffledPlan | SequentialPlan,
        steps: range,
        encode: EncodeSettings,
        *,
        rot180_prob: float = 0.0,
        seed: int = 0,
        rank: int = 0,
        cache_groups: int = 16,
        cache_samples: int = 0,
    ) -> None:
        super().__init__()
        self.index, self.plan, self.steps, self.encode = index, plan, steps, encode
        self.rot180_prob, self.seed, self.rank, self.cache_groups = rot180_prob, seed, rank, cache_groups
        self.cache_samples = cache_samples  # encoded samples kept per worker (runs that cycle over a few frames)

    def __len__(self) -> int:
        return len(self.steps)

    def reader(self) -> RowGroupReader:
        """A worker's row groups: its LRU of ``cache_groups``, read ahead when the shards lie on an object store."""
        remote = isinstance(self.index.data_dir, ObjectPath)
        return RowGroupReader(self.index, COLUMNS, self.cache_groups, READ_AHEAD_THREADS if remote else 0)

    def _rows(self, refs: list[RowRef], reader: RowGroupReader) -> list[dict]:
        return [reader.get(ref.group).slice(ref.row, 1).to_pylist()[0] for ref in refs]

    def batch_at(self, step: int, cache: RowGroupReader | None = None, encoded: OrderedDict | None = None) -> StepBatch:
        refs = self.plan.batch(step)
        encoded = OrderedDict() if encoded is None else encoded
        todo = [r for r in refs if r not in encoded]
        rows = dict(zip(todo, self._rows(todo, self.reader() if cache is None else cache)))
        samples = []
        for ref in refs:
            if ref in encoded:
                encoded.move_to_end(ref)
                samples.append(encoded[ref])
                continue
            enc = self.encode
            try:
                sample = encode_row(
                    rows[ref],
                    enc.image_hw,
                    enc.max_polylines,
                    enc.num_points,
                    enc.dense_hw,
                    enc.correction,
                )
            except DataError as exc:
                raise DataError(f"{self.index.groups[ref.group].shard}: {exc}") from None
            samples.append(sample)
            if self.cache_samples:
                encoded[ref] = sample
                while len(encoded) > self.cache_samples:
                    encoded.popitem(last=False)
        if self.rot180_prob > 0:
            flips = np.random.default_rng((self.seed, step, self.rank)).random(len(samples)) < self.rot180_prob
            samples = [rotate_180(s) if f else s for s, f in zip(samples, flips)]
        return {**collate(samples), "step": step}

    def __iter__(self) -> Iterator[StepBatch]:
        info = get_worker_info()
        wid, nw = (info.id, info.num_workers) if info else (0, 1)
        reader = self.reader()
        encoded: OrderedDict = OrderedDict()
        mine = self.steps[wid::nw]
        try:
            for k, step in enumerate(mine):
                if reader.threads:  # this step's groups first, then those of the next READ_AHEAD_STEPS steps
                    first = k if k == 0 else k + READ_AHEAD_STEPS
                    coming = mine[first : k + 1 + READ_AHEAD_STEPS]
                    reader.prefetch(ref.group for s in coming for ref in self.plan.batch(s))
                yield self.batch_at(step, reader, encoded)
        finally:
            reader.close()


def _worker_init(_: int) -> None:
    torch.set_num_threads(1)  # (OpenCV is single-threaded already: see ``samples``)
    # a batch that cannot be handed over is reported in one line, not a traceback of the queue's thread; the
    # main process then stops with CheckedLoader's error (multiprocessing's hook for this, as concurrent.futures')
    # (the hook is private: the stubs do not declare it)
    multiprocessing.queues.Queue._on_queue_feeder_error = staticmethod(_feeder_error)  # type: ignore[attr-defined]


def _feeder_error(exc: BaseException, _obj: object) -> None:
    print(
        f"data-loader worker {os.getpid()}: a batch cannot be handed over ({type(exc).__name__}: {exc})",
        file=sys.stderr,
    )


def default_workers() -> int:
    """Data-loader workers when none are configured: the cores this process may use, minus one for the model,
    at most 8 (0 on a single core: decoding in the training process is then cheaper than a worker)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(0, min(8, cores - 1))


class CheckedLoader:
    """A DataLoader over a ``BatchStream`` that checks every planned step arrives, in order. A worker whose batch
    cannot be handed over (e.g. shared memory past a file-size limit, ``ulimit -f``) only prints a traceback in its
    queue thread, and the DataLoader would then end early: silently fewer frames, exit status 0."""

    def __init__(self, loader: DataLoader, steps: range) -> None:
        self.loader, self.steps = loader, steps

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self) -> Iterator[StepBatch]:
        expected = iter(self.steps)
        for batch in self.loader:
            step = next(expected, None)
            if batch["step"] != step:
                raise self._lost(step)
            yield batch
        missing = next(expected, None)
        if missing is not None:
            raise self._lost(missing)

    def _lost(self, step: int | None) -> DataError:
        return DataError(
            f"the data loader lost the batch of step {step} ({self.loader.num_workers} worker processes): a worker "
            "could not hand it over (see the worker's line above: shared memory in /dev/shm or a file-size limit, "
            "ulimit -f). Free /dev/shm or lift the limit, or run with 0 workers"
        )


def make_loader(stream: BatchStream, num_workers: int, prefetch: int = 2, pin_memory: bool = False) -> CheckedLoader:
    """A DataLoader over whole batches (``batch_size=None``): ``prefetch`` batches in flight per worker; every
    planned step is checked to arrive (``CheckedLoader``)."""
    kwargs: dict[str, Any] = (
        {"prefetch_factor": max(1, prefetch), "worker_init_fn": _worker_init} if num_workers > 0 else {}
    )
    loader = DataLoader(stream, batch_size=None, num_workers=num_workers, pin_memory=pin_memory, **kwargs)
    return CheckedLoader(loader, stream.steps)


def inference_loader(
    data_dir: str | Path,
    split: str | None,
    splits_file: str | Path | None,
    mcfg: ModelConfig,
    batch_size: int = 8,
    workers: int | None = None,
    frame_ids: set[str] | None = None,
    prefetch: int = 2,
    pin_memory: bool = False,
    limit: int | None = None,
) -> tuple[CheckedLoader, int]:
    """(loader, number of frames): a split's frames in file order (the first ``limit``), batched, for predict,
    calibrate, priors and validation. The DataLoader can be iterated again (validation runs several times)."""
    from .batch_plans import SequentialPlan

    index = RowGroupIndex.build(data_dir, split, splits_file, frame_ids)
    plan = SequentialPlan(index, batch_size, limit)
    stream = BatchStream(index, plan, range(plan.num_batches), EncodeSettings.for_model(mcfg, data_dir))
    workers = min(default_workers(), 2) if workers is None else workers
    return make_loader(stream, workers, prefetch, pin_memory), plan.num_rows
