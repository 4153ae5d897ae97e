"""Reading a dataset folder (a local path or an ``s3://`` / ``gs://`` URI): the manifest, streaming rows shard by
shard, row group by row group."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterator

import pyarrow as pa

from ..errors import InputFileError
from ..storage.location import Location, as_location, open_parquet
from ..storage.object_path import ObjectPath

MANIFEST = "manifest.json"


class DatasetReader:
    def __init__(self, folder: str | Path | ObjectPath) -> None:
        self.folder = as_location(folder, "the dataset folder")
        path = self.folder / MANIFEST
        if not path.is_file():
            raise InputFileError(path, "no manifest.json: not a dataset folder (build one with `smart dataset build`)")
        try:
            self.manifest = json.loads(path.read_text())
        except ValueError as exc:
            raise InputFileError(path, f"malformed manifest ({exc})") from None

    @property
    def shard_paths(self) -> list[Location]:
        return [self.folder / s["path"] for s in self.manifest.get("shards", [])]

    def iter_rows(self, columns: list[str] | None = None, frame_ids: set[str] | None = None) -> Iterator[dict]:
        """Rows as dicts, streaming one row group at a time (memory bounded by the row-group size)."""
        for shard in self.shard_paths:
            for g, table in _row_groups(shard, columns):
                for row in table.to_pylist():
                    if frame_ids is None or row["frame_id"] in frame_ids:
                        yield row

    def row(self, frame_id: str) -> dict:
        for r in self.iter_rows(frame_ids={frame_id}):
            return r
        raise InputFileError(self.folder, f"frame {frame_id!r} is not in this dataset")

    def frame_ids(self) -> list[str]:
        return [r["frame_id"] for r in self.iter_rows(columns=["frame_id"])]


def _row_groups(shard: Location, columns: list[str] | None) -> Iterator[tuple[int, pa.Table]]:
    """(group number, table) for every row group of ``shard``; a missing, truncated or foreign file is one error
    naming the shard (pyarrow's own errors name neither the file nor what to do)."""
    if not shard.is_file():
        raise InputFileError(shard, "shard listed in manifest.json is missing; rebuild the dataset")
    try:
        pf = open_parquet(shard)
        for g in range(pf.num_row_groups):
            yield g, pf.read_row_group(g, columns=columns)
    except (OSError, ValueError, KeyError) as exc:  # pyarrow.ArrowInvalid is a ValueError
        raise InputFileError(
            shard,
            f"unreadable shard ({type(exc).__name__}: {str(exc)[:200]}); "
            "rebuild the dataset (`smart dataset build … --overwrite`)",
        ) from None
