"""Row groups for one data-loader worker: a small LRU of decoded tables and, over an object store, read-ahead.

``RowGroupReader.get(g)`` returns row group ``g`` of the index (``RowGroupIndex.groups[g]``) with the loader's
columns. The last ``cache_groups`` tables are kept (memory: that many row groups per worker). Each shard's
Parquet footer is read once per worker (its ``ParquetFile`` is kept open, at most ``MAX_OPEN_SHARDS``).

Read-ahead: over an object store a row group costs a round trip or two (≈ 10–100 ms) before any decoding, so
``prefetch(groups)`` starts reading the groups of the coming steps in ``threads`` background threads while the
worker decodes the current batch; ``get`` then waits for a read already in flight instead of starting one. At
most ``threads × 2`` reads are in flight, so memory stays bounded. Local shards are read directly (the page
cache is the read-ahead), exactly as before. Only timing depends on it: every batch is the same either way.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from concurrent.futures import Future, ThreadPoolExecutor

import pyarrow as pa
import pyarrow.parquet as pq

from smartdata.storage.location import Location, open_parquet

from ..errors import DataError
from .shard_index import RowGroupIndex

MAX_OPEN_SHARDS = 8


class RowGroupReader:
    def __init__(self, index: RowGroupIndex, columns: list[str], cache_groups: int, threads: int = 0) -> None:
        self.index, self.columns, self.cache_groups = index, columns, max(1, cache_groups)
        self.threads = threads
        self._tables: OrderedDict[int, pa.Table] = OrderedDict()
        self._files: OrderedDict[str, pq.ParquetFile] = OrderedDict()
        self._pending: dict[int, Future[pa.Table]] = {}
        self._footers: dict[str, pq.FileMetaData] = {}
        self._pool: ThreadPoolExecutor | None = None

    def _file(self, shard: Location) -> pq.ParquetFile:
        key = str(shard)
        pf = self._files.get(key)
        if pf is None:
            pf = open_parquet(shard)
            self._files[key] = pf
            while len(self._files) > MAX_OPEN_SHARDS:
                self._files.popitem(last=False)
        else:
            self._files.move_to_end(key)
        return pf

    def _metadata(self, shard: Location) -> pq.FileMetaData:
        meta = self._footers.get(str(shard))
        if meta is None:
            meta = open_parquet(shard).metadata
            self._footers[str(shard)] = meta  # (a few KB per shard; two threads may both read it once)
        return meta

    def _read(self, gi: int) -> pa.Table:
        g = self.index.groups[gi]
        try:
            if self.threads:  # threads share no ParquetFile, only its footer: a read is the column chunks' requests
                return open_parquet(g.shard, self._metadata(g.shard)).read_row_group(g.group, columns=self.columns)
            return self._file(g.shard).read_row_group(g.group, columns=self.columns)
        except (OSError, ValueError) as exc:
            raise DataError(
                f"{g.shard}: row group {g.group} cannot be read ({type(exc).__name__}: {exc}); rebuild the dataset"
            ) from None

    def prefetch(self, groups: Iterable[int]) -> None:
        """Start reading ``groups`` (those neither cached nor in flight) in the background; no-op without threads."""
        if not self.threads:
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="row-group-read-ahead")
        for gi in groups:
            if len(self._pending) >= 2 * self.threads:
                break
            if gi not in self._tables and gi not in self._pending:
                self._pending[gi] = self._pool.submit(self._read, gi)

    def get(self, gi: int) -> pa.Table:
        table = self._tables.get(gi)
        if table is not None:
            self._tables.move_to_end(gi)
            return table
        pending = self._pending.pop(gi, None)
        table = pending.result() if pending is not None else self._read(gi)
        self._tables[gi] = table
        while len(self._tables) > self.cache_groups:
            self._tables.popitem(last=False)
        return table

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        self._pending.clear()
