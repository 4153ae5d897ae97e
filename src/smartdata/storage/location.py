"""Where a dataset, an input or a shard lies: a local ``Path`` or an ``ObjectPath`` (``s3://``, ``gs://``).

``as_location`` turns what a user typed into one of them; local paths stay ``pathlib.Path`` objects, so every
local read and write is exactly what it was. ``open_parquet`` opens a shard either way (over a store: one ranged
read for the footer, then each row group's column chunks coalesced into few requests, ``pre_buffer``);
``local_copy`` gives a library that reads only local files (osmium) a verified local copy of an object, cached
under a key made of the URI, size and modification time (never a credential: URIs hold none).
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import TypeAlias

import pyarrow.parquet as pq

from .filesystem import storage_error
from .object_path import ObjectPath
from .uri import is_uri

Location: TypeAlias = Path | ObjectPath


def as_location(path: str | Path | ObjectPath, setting: str = "the path") -> Location:
    """``s3://…`` / ``gs://…`` → ``ObjectPath``; anything else → ``Path`` (unchanged)."""
    if isinstance(path, (Path, ObjectPath)):
        return path
    return ObjectPath.parse(path, setting) if is_uri(path) else Path(path)


def is_remote(path: str | Path | ObjectPath) -> bool:
    return isinstance(path, ObjectPath) or is_uri(path)


def open_parquet(path: Location, metadata: pq.FileMetaData | None = None) -> pq.ParquetFile:
    """A Parquet file on disk or in a store (pyarrow's OSError / ArrowInvalid as they were for local files);
    ``metadata``: its footer read earlier (no request for it again)."""
    if isinstance(path, Path):
        return pq.ParquetFile(path, metadata=metadata)
    return pq.ParquetFile(path.open_input(), metadata=metadata, pre_buffer=True)


def local_copy(path: Location, cache_root: str | Path | None = None) -> Path:
    """``path`` itself when local; else a local copy under ``<cache_root>/objects/<key>/<name>`` (the system's
    temporary folder without a local cache root), fetched once per (URI, size, mtime) and written atomically."""
    if isinstance(path, Path):
        return path
    from ..atomic import atomic_write_bytes

    stat = path.stat()
    key = hashlib.sha256(f"{path}\0{stat.st_size}\0{stat.st_mtime_ns}".encode()).hexdigest()[:24]
    root = Path(cache_root) if cache_root is not None and not is_uri(str(cache_root)) else Path(tempfile.gettempdir())
    target = root / "objects" / key / path.name
    if target.is_file() and target.stat().st_size == stat.st_size:
        return target
    data = path.read_bytes()
    if len(data) != stat.st_size:
        raise storage_error(path, "copy it", OSError(f"read {len(data)} of {stat.st_size} bytes"))
    atomic_write_bytes(target, data)
    return target
