"""Which rows make the batch of step k: a pure function of (seed, step, world size, batch size) and the index.

``ShuffledPlan`` (training). Per epoch e, the row groups are permuted with a generator seeded by (seed, e) and
dealt to the ranks, each next group to the rank with the fewest rows so far (balanced, no overlap). Each rank
shuffles its rows inside windows of ``mix_groups`` consecutive groups (a block shuffle: rows of different
scenarios mix in a batch, while a data-loader worker only holds a window's row groups in memory). Every rank
runs the same number of steps in an epoch, ``min_r ⌊rows_r / B⌋`` (the few rows left over differ every epoch),
so no rank waits for another at the end of an uneven shard. The number of data-loader workers plays no part:
workers 0 and 2 give the same batches in the same order.

``SequentialPlan`` (prediction, validation, calibration, prior export): the rows in file order, cut into
batches of ``B`` (the last one shorter).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError
from .shard_index import RowGroupIndex, RowRef


@dataclass(frozen=True)
class _EpochLayout:
    steps: int
    groups: np.ndarray  # [n] int64: this rank's rows, group index
    rows: np.ndarray  # [n] int64: row position in the group


@dataclass
class ShuffledPlan:
    index: RowGroupIndex
    batch_size: int
    seed: int
    rank: int = 0
    world_size: int = 1
    mix_groups: int = 8
    _cache: dict = field(default_factory=dict, repr=False)
    _epoch_starts: list = field(default_factory=lambda: [0], repr=False)  # first step of epochs 0, 1, …

    def __post_init__(self) -> None:
        if len(self.index.groups) < self.world_size:
            raise DataError(
                f"{self.index.data_dir}: {len(self.index.groups)} row groups for {self.world_size} ranks; "
                "every rank needs at least one: use fewer ranks or rebuild with a smaller [output] "
                "row_group_rows"
            )
        if self.batch_size < 1 or self.mix_groups < 1:
            raise DataError(f"batch_size ({self.batch_size}) and mix_groups ({self.mix_groups}) must be ≥ 1")

    def _layout(self, epoch: int) -> _EpochLayout:
        if epoch in self._cache:
            return self._cache[epoch]
        counts = [len(g.rows) for g in self.index.groups]
        perm = np.random.default_rng([self.seed, epoch, 17]).permutation(len(counts))
        heap = [(0, r) for r in range(self.world_size)]
        mine: list[int] = []
        loads = [0] * self.world_size
        for g in perm.tolist():
            load, r = heapq.heappop(heap)
            loads[r] = load + counts[g]
            heapq.heappush(heap, (loads[r], r))
            if r == self.rank:
                mine.append(g)
        steps = max(1, min(loads) // self.batch_size)
        gs, rs = [], []
        for w, start in enumerate(range(0, len(mine), self.mix_groups)):
            window = mine[start : start + self.mix_groups]
            win_groups = np.concatenate([np.full(counts[i], i, np.int64) for i in window])
            win_rows = np.concatenate([np.asarray(self.index.groups[i].rows, np.int64) for i in window])
            order = np.random.default_rng([self.seed, epoch, self.rank, w, 29]).permutation(len(win_groups))
            gs.append(win_groups[order])
            rs.append(win_rows[order])
        layout = _EpochLayout(steps, np.concatenate(gs), np.concatenate(rs))
        # this epoch and its neighbours only (read-ahead looks a few steps past an epoch's end): memory stays at a
        # few times one rank's share of the index
        self._cache = {**{e: v for e, v in self._cache.items() if abs(e - epoch) == 1}, epoch: layout}
        return layout

    def epoch_of(self, step: int) -> tuple[int, int]:
        """(epoch, step inside the epoch) of a global step."""
        while self._epoch_starts[-1] <= step:
            e = len(self._epoch_starts) - 1
            self._epoch_starts.append(self._epoch_starts[-1] + self._layout(e).steps)
        e = int(np.searchsorted(self._epoch_starts, step, side="right")) - 1
        return e, step - self._epoch_starts[e]

    def batch(self, step: int) -> list[RowRef]:
        epoch, k = self.epoch_of(step)
        lay = self._layout(epoch)
        sl = slice(k * self.batch_size, (k + 1) * self.batch_size)
        return [RowRef(int(g), int(r)) for g, r in zip(lay.groups[sl], lay.rows[sl])]


@dataclass
class SequentialPlan:
    index: RowGroupIndex
    batch_size: int
    limit: int | None = None  # only the first ``limit`` rows

    def __post_init__(self) -> None:
        self._refs = self.index.refs()[: self.limit]

    @property
    def num_rows(self) -> int:
        return len(self._refs)

    @property
    def num_batches(self) -> int:
        return -(-len(self._refs) // self.batch_size)

    def batch(self, step: int) -> list[RowRef]:
        return self._refs[step * self.batch_size : (step + 1) * self.batch_size]
