"""Writes that a reader never sees half done, on disk and on object stores.

Local paths go through ``atomic.py`` (temporary file, fsync, rename), unchanged. Object stores have no rename:

* ``put_object`` (progress records, ``plan.json``, ``splits.json``, ``skipped.jsonl``, the manifest, the lock):
  the bytes are handed over in one write and sent when the stream closes, as one PUT (or one multipart upload
  completed at the end): the object appears whole or not at all. Up to ``SINGLE_PUT_MAX_BYTES``; larger objects
  are published like shards.
* ``publish_object`` (shards): PUT under a temporary key beside the target (``.tmp-<name>.<host>.<pid>.<rand>``),
  one server-side copy to the final key, then the temporary is deleted. A build killed mid-upload leaves at most
  the temporary, which readers never list (they read the keys a manifest or a progress record names) and which
  the next build on this host removes (``remove_stale_temps``).
* The manifest is written last: it is the commit point of a dataset, as on disk.
"""

from __future__ import annotations

import json
import secrets
from pathlib import Path

from .. import atomic
from .filesystem import storage_error
from .location import Location
from .object_path import ObjectPath

SINGLE_PUT_MAX_BYTES = 5 << 20  # below the multipart part size: one request when the stream closes


def put_object(path: ObjectPath, data: bytes) -> None:
    """``data`` at ``path`` in one request (objects up to ``SINGLE_PUT_MAX_BYTES``; larger: ``publish_object``)."""
    if len(data) > SINGLE_PUT_MAX_BYTES:
        publish_object(path, data)
        return
    try:
        with path.fs.open_output_stream(path.fs_path) as out:
            out.write(data)
    except (OSError, ValueError) as exc:
        raise storage_error(path, "write it", exc) from None


def publish_object(path: ObjectPath, data: bytes) -> None:
    """``data`` under a temporary key, then copied to ``path`` in one server-side copy; the temporary removed."""
    tmp = path.parent / f".tmp-{path.name}.{atomic.temp_tag()}.{secrets.token_hex(4)}"
    fs = path.fs
    try:
        with fs.open_output_stream(tmp.fs_path) as out:
            out.write(data)
        size = fs.get_file_info(tmp.fs_path).size
        if size != len(data):
            raise OSError(f"the store holds {size} of {len(data)} bytes")
        fs.copy_file(tmp.fs_path, path.fs_path)
    except (OSError, ValueError) as exc:
        raise storage_error(path, "write it", exc) from None
    finally:
        try:
            fs.delete_file(tmp.fs_path)
        except (OSError, ValueError):
            pass  # removed by the next build here (remove_stale_temps)


def write_bytes(path: Location, data: bytes) -> None:
    if isinstance(path, Path):
        atomic.atomic_write_bytes(path, data)
    else:
        put_object(path, data)


def write_text(path: Location, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def write_json(path: Location, obj: object) -> None:
    """As ``atomic.atomic_write_json``: the same bytes on disk and in a store."""
    write_text(path, json.dumps(obj, indent=1, sort_keys=False) + "\n")


def remove_stale_temps(folder: Location) -> int:
    """``atomic.remove_stale_temps`` for disk and stores: the temporaries of dead processes of this host."""
    if isinstance(folder, Path):
        return atomic.remove_stale_temps(folder)
    me = atomic.temp_tag().split(".")[0]
    removed = 0
    for e in folder.iterdir():
        parts = e.name.rsplit(".", 3)
        if not e.name.startswith(".tmp-") or len(parts) != 4 or not parts[2].isdigit():
            continue
        if parts[1] == me and not atomic.pid_alive(int(parts[2])):
            e.unlink(missing_ok=True)
            removed += 1
    return removed


def remove_tree(path: Location) -> None:
    """Delete a file or a folder (every key under a prefix)."""
    if isinstance(path, Path):
        import shutil

        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
        return
    try:
        info = path.info()
        if info.type.name == "Directory":
            path.fs.delete_dir(path.fs_path)
        elif info.type.name == "File":
            path.fs.delete_file(path.fs_path)
    except (OSError, ValueError) as exc:
        raise storage_error(path, "delete it", exc) from None
