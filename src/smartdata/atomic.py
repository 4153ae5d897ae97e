"""Atomic file writes: write a temporary file in the same folder, fsync, then rename over the target.

A reader never sees a half-written file, a killed writer leaves at most a ``.tmp-*`` file behind, and
parallel writers of the same content are safe (the last rename wins, both are complete).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    target = Path(path)
    fd, tmp = make_temp(target)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def make_temp(target: Path) -> tuple[int, str]:
    """A temporary file beside ``target`` (folder created); an unwritable folder is one error naming it."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        return tempfile.mkstemp(prefix=f".tmp-{target.name}.", dir=target.parent)
    except PermissionError:
        from .errors import InputFileError

        raise InputFileError(
            target.parent, f"cannot write {target.name} here (permission denied); choose a writable output folder"
        ) from None


def default_file_mode() -> int:
    """0o666 less the process umask (0o644 under umask 022): what ``open()`` would give a new file. ``mkstemp``
    creates 0o600 files, which would make a shared dataset or tile cache unreadable for teammates."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1, sort_keys=False) + "\n")


class CloseOrAbort:
    """``with`` support for streaming writers: ``close()`` (which publishes the file) when the block completes,
    ``abort()`` (which removes every temporary) when it raises."""

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *_) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
