"""Which rows of which row groups a run reads: the dataset's frames, filtered by split, by row group.

Built once per run from the ``frame_id`` column only (a few bytes per frame: 810k frames index in seconds and
a few tens of MB), so the loader knows every batch before it decodes a single image. A row is addressed by
``RowRef(group, row)``: ``group`` indexes ``RowGroupIndex.groups``, ``row`` is the row's position in that group.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, cast

import pyarrow.parquet as pq

from smartdata.dataset.split_file import split_ids
from smartdata.shards.reader import DatasetReader

from ..errors import DataError


class RowRef(NamedTuple):
    group: int  # index into RowGroupIndex.groups
    row: int  # row position inside that row group


@dataclass(frozen=True)
class RowGroup:
    shard: Path
    group: int  # row-group number inside the shard
    rows: tuple[int, ...]  # positions (inside the group) of the rows this run reads, in file order


@dataclass(frozen=True)
class RowGroupIndex:
    data_dir: Path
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
            table = pq.ParquetFile(g.shard).read_row_group(g.group, columns=["frame_id"])
            ids = cast("list[str]", table.column(0).to_pylist())  # frame_id: a string column without nulls
            out.extend(ids[i] for i in g.rows)
        return out

    @classmethod
    def build(
        cls,
        data_dir: str | Path,
        split: str | None,
        splits_file: str | Path | None = None,
        frame_ids: set[str] | None = None,
    ) -> "RowGroupIndex":
        """``split`` (from ``splits_file``, default ``<data_dir>/splits.json``; None: every frame), optionally
        narrowed to ``frame_ids``."""
        d = Path(data_dir)
        keep = split_ids(d, split, splits_file)
        if frame_ids is not None:
            keep = set(frame_ids) if keep is None else keep & set(frame_ids)
        groups = []
        for shard in DatasetReader(d).shard_paths:
            try:
                pf = pq.ParquetFile(shard)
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
        return cls(d, tuple(groups))
