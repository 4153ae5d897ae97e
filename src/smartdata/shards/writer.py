"""Writing one shard atomically: zstd-compressed Parquet, row groups sized for streaming; a full disk is one
``OutputWriteError`` naming the shard, and leaves no partial file."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import TypedDict

import pyarrow as pa
import pyarrow.parquet as pq

from ..atomic import default_file_mode, make_temp, raise_if_disk_full
from .schema import SCHEMA


class ShardInfo(TypedDict):
    """What ``write_shard`` wrote: its row count, size and sha256 (hex)."""

    rows: int
    bytes: int
    sha256: str


def write_shard(path: str | Path, rows: list[dict], row_group_rows: int = 64) -> ShardInfo:
    """Write rows (schema v1 dicts) to ``path`` via a temporary file + rename; returns {rows, bytes, sha256}."""
    path = Path(path)
    table = pa.Table.from_pylist(rows, schema=SCHEMA)
    fd, tmp = make_temp(path)
    os.close(fd)
    try:
        pq.write_table(
            table, tmp, compression="zstd", row_group_size=max(1, row_group_rows), write_statistics=["frame_id", "city"]
        )
        with open(tmp, "rb") as fh:
            digest = hashlib.sha256()
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                digest.update(chunk)
            os.fsync(fh.fileno())
        os.chmod(tmp, default_file_mode())
        size = os.path.getsize(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        raise_if_disk_full(exc, path)
        raise
    return {"rows": table.num_rows, "bytes": size, "sha256": digest.hexdigest()}


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
