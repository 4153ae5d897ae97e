"""Writing one shard atomically, on disk or to an object store: zstd-compressed Parquet, row groups sized for
streaming; a full disk is one ``OutputWriteError`` naming the shard, and leaves no partial file."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import TypedDict

import pyarrow as pa
import pyarrow.parquet as pq

from ..atomic import default_file_mode, make_temp, raise_if_disk_full
from ..storage.location import as_location
from ..storage.object_path import ObjectPath
from ..storage.object_writes import publish_object
from ..storage.uri import is_uri
from .schema import SCHEMA


class ShardInfo(TypedDict):
    """What ``write_shard`` wrote: its row count, size and sha256 (hex)."""

    rows: int
    bytes: int
    sha256: str


def _write_table(table: pa.Table, where: str | pa.NativeFile, row_group_rows: int) -> None:
    pq.write_table(
        table, where, compression="zstd", row_group_size=max(1, row_group_rows), write_statistics=["frame_id", "city"]
    )


def write_shard(path: str | Path | ObjectPath, rows: list[dict], row_group_rows: int = 64) -> ShardInfo:
    """Write rows (schema v1 dicts) to ``path`` via a temporary file + rename; returns {rows, bytes, sha256}.

    On an object store the same bytes are made in memory and published under a temporary key, then copied
    (``storage/object_writes.publish_object``)."""
    table = pa.Table.from_pylist(rows, schema=SCHEMA)
    if isinstance(path, ObjectPath) or is_uri(path):
        target = path if isinstance(path, ObjectPath) else ObjectPath.parse(str(path))
        sink = pa.BufferOutputStream()
        _write_table(table, sink, row_group_rows)
        data = sink.getvalue().to_pybytes()
        publish_object(target, data)
        return {"rows": table.num_rows, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    path = Path(path)
    fd, tmp = make_temp(path)
    os.close(fd)
    try:
        _write_table(table, tmp, row_group_rows)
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


def file_sha256(path: str | Path | ObjectPath) -> str:
    if isinstance(path, ObjectPath) or is_uri(path):
        return hashlib.sha256(as_location(path).read_bytes()).hexdigest()
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
