"""Which rows of which row groups a run reads: the dataset's frames, filtered by split, by row group.

Built once per run from the ``frame_id`` column only (a few bytes per frame: 810k frames index in seconds and
a few tens of MB), so the loader knows every batch before it decodes a single image. The dataset may lie on an
object store (``s3://`` / ``gs://``): its shards are then indexed by ``INDEX_THREADS`` threads at once (a shard
costs a few round trips: its footer, then its ``frame_id`` chunks). A row is addressed by
``RowRef(group, row)``: ``group`` indexes ``RowGroupIndex.groups``, ``row`` is the row's position in that group.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, cast

import pyarrow as pa

from smartdata.dataset.split_file import split_ids
from smartdata.shards.reader import DatasetReader
from smartdata.storage.location import Location, as_location, open_parquet
from smartdata.storage.object_path import ObjectPath

from ..errors import DataError


class RowRef(NamedTuple):
    group: int  # index into RowGroupIndex.groups
    row: int  # row position inside that row group


INDEX_THREADS = 8  # shards indexed at once when they lie on an object store


@dataclass(frozen=True)
class RowGroup:
    shard: Location
    group: int  # row-group number inside the shard
    rows: tuple[int, ...]  # positions (inside the group) of the rows this run reads, in file order

    def read(self, columns: list[str] | None = None) -> pa.Table:
        """The whole row group (every row, not only ``rows``) with ``columns``."""
        return open_parquet(self.shard).read_row_group(self.group, columns=columns)


@dataclass(frozen=True)
class RowGroupIndex:
    data_dir: Location
    groups: tuple[RowGroup, ...]  # only groups with at least one row of the split, in shard / group order

    @property
    def num_rows(self) -> int:
        return sum(len(g.rows) for g in self.groups)

    def refs(self) -> list[RowRef]:
        """Every row in file order."""
        return [RowRef(gi, r) for gi, g in enumerate(self.groups) for r in g.rows]

    def frame_ids(self) -> list[str]:
        """Every row's frame id in file order (read again from the shards: the index keeps positions only)."""
        out: list[str] = []
        for g in self.groups:
            table = g.read(columns=["frame_id"])
            ids = cast("list[str]", table.column(0).to_pylist())  # frame_id: a string column without nulls
            out.extend(ids[i] for i in g.rows)
        return out

    @classmethod
    def build(
        cls,
        data_dir: str | Path | ObjectPath,
        split: str | None,
        splits_file: str | Path | None = None,
        frame_ids: set[str] | None = None,
    ) -> "RowGroupIndex":
        """``split`` (from ``splits_file``, default ``<data_dir>/splits.json``; None: every frame), optionally
        narrowed to ``frame_ids``."""
        d = as_location(data_dir, "--data")
        keep = split_ids(d, split, splits_file)
        if frame_ids is not None:
            keep = set(frame_ids) if keep is None else keep & set(frame_ids)
        shards = DatasetReader(d).shard_paths
        if isinstance(d, ObjectPath) and len(shards) > 1:
            with ThreadPoolExecutor(INDEX_THREADS, thread_name_prefix="shard-index") as pool:
                per_shard = list(pool.map(lambda s: _shard_groups(s, keep), shards))
        else:
            per_shard = [_shard_groups(s, keep) for s in shards]
        return cls(d, tuple(g for groups in per_shard for g in groups))


def _shard_groups(shard: Location, keep: set[str] | None) -> list[RowGroup]:
    """The row groups of ``shard`` holding rows of ``keep`` (None: every row)."""
    groups = []
    try:
        pf = open_parquet(shard)
        for g in range(pf.num_row_groups):
            ids = pf.read_row_group(g, columns=["frame_id"]).column(0).to_pylist()
            rows = tuple(i for i, fid in enumerate(ids) if keep is None or fid in keep)
            if rows:
                groups.append(RowGroup(shard, g, rows))
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise DataError(
            f"{shard}: cannot read the shard ({type(exc).__name__}: {exc}); "
            "rebuild the dataset or remove the shard from its manifest"
        ) from None
    return groups
