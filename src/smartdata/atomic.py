"""Atomic file writes: write a temporary file in the same folder, fsync, then rename over the target.

A reader never sees a half-written file, a killed writer leaves at most a ``.tmp-*`` file behind, and
parallel writers of the same content are safe (the last rename wins, both are complete), also from several
machines on one shared filesystem (temporary names carry host, pid and 32 random bits and are created
exclusively; ``rename`` is atomic on POSIX and NFS).
A full disk or a file-size limit (ENOSPC, EDQUOT, EFBIG) is one :class:`OutputWriteError` naming the target;
the temporary is removed and the target keeps its earlier content. Folders are published the same way
(:func:`publish_folder`: render into a temporary folder, rename it into place; the first complete one wins).
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import shutil
import socket
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Self

DISK_FULL_ERRNOS = {errno.ENOSPC: "no space left on the device", errno.EFBIG: "file too large (a file-size limit)"}
if hasattr(errno, "EDQUOT"):
    DISK_FULL_ERRNOS[errno.EDQUOT] = "disk quota exceeded"


def disk_full_problem(exc: BaseException) -> str | None:
    """What a write failure means when it is a full disk or a size limit (None otherwise); torch's writer reports
    those as a RuntimeError ("file write failed"), so the chain of causes is searched too."""
    seen = 0
    cur: BaseException | None = exc
    while cur is not None and seen < 8:
        if isinstance(cur, OSError) and cur.errno in DISK_FULL_ERRNOS:
            return DISK_FULL_ERRNOS[cur.errno]
        text = str(cur) if isinstance(cur, RuntimeError) else ""
        if "No space left on device" in text:
            return DISK_FULL_ERRNOS[errno.ENOSPC]
        if "File too large" in text:
            return DISK_FULL_ERRNOS[errno.EFBIG]
        if "file write failed" in text or "PytorchStreamWriter" in text or "inline_container" in text:  # torch.save
            return "the write failed (no space left on the device, or a file-size limit)"
        cur, seen = cur.__cause__ or cur.__context__, seen + 1
    return None


def raise_if_disk_full(exc: BaseException, target: str | Path) -> None:
    """Re-raise a full disk / size limit while writing ``target`` as one :class:`OutputWriteError`."""
    problem = disk_full_problem(exc)
    if problem is not None:
        from .errors import OutputWriteError

        raise OutputWriteError(target, f"{problem}; free space (or raise the limit) and rerun") from None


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
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise_if_disk_full(exc, target)
        raise


_OWN_TEMPS: set[str] = set()  # temporaries this process made (renamed or removed ones are pruned as it goes)
_OWN_TEMPS_LOCK = threading.Lock()  # writer threads (the tile fetcher's pool) add and prune at the same time
_PRUNE_AT = 256


def make_temp(target: Path) -> tuple[int, str]:
    """A temporary file beside ``target`` (folder created); an unwritable folder is one error naming it.

    Its name is recorded before the file exists, so ``remove_own_temps`` finds it whenever a Ctrl-C lands, also in
    the moment between its creation and the writer's ``try`` block."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        while True:
            tmp = str(target.parent / f".tmp-{target.name}.{temp_tag()}.{secrets.token_hex(4)}")
            with _OWN_TEMPS_LOCK:  # recorded and created at once: another thread's pruning never sees it in between
                _OWN_TEMPS.add(tmp)
                try:
                    fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
                except FileExistsError:  # pragma: no cover - 32 random bits: another process's name
                    _OWN_TEMPS.discard(tmp)
                    continue
            return fd, _pruned(tmp)
    except PermissionError:
        from .errors import InputFileError

        raise InputFileError(
            target.parent, f"cannot write {target.name} here (permission denied); choose a writable output folder"
        ) from None
    except OSError as exc:
        raise_if_disk_full(exc, target)
        raise


def _pruned(tmp: str) -> str:
    with _OWN_TEMPS_LOCK:
        if len(_OWN_TEMPS) > _PRUNE_AT:  # forget the temporaries that were renamed into place or removed
            _OWN_TEMPS.difference_update([t for t in _OWN_TEMPS if not os.path.lexists(t)])  # tmp exists: kept
    return tmp


def remove_own_temps() -> int:
    """Remove every temporary file this process made that still exists (``smart`` calls it when a command is
    interrupted or fails); returns how many. Files renamed into place no longer carry their temporary name."""
    removed = 0
    with _OWN_TEMPS_LOCK:
        own = list(_OWN_TEMPS)
    for tmp in own:
        try:
            os.unlink(tmp)
            removed += 1
        except FileNotFoundError:
            pass
        except OSError:  # pragma: no cover - an unwritable folder: left for the next run's stale-temp sweep
            continue
        with _OWN_TEMPS_LOCK:
            _OWN_TEMPS.discard(tmp)
    return removed


def temp_tag() -> str:
    """``<host>.<pid>``: which machine and process made a temporary (stale ones of dead processes can be told)."""
    host = "".join(c if c.isalnum() or c in "-_" else "_" for c in socket.gethostname())[:40] or "host"
    return f"{host}.{os.getpid()}"


def publish_folder(folder: Path, fill: Callable[[Path], object]) -> bool:
    """Make ``folder`` by ``fill(tmp)`` into a fresh temporary folder beside it, then rename it into place.

    Concurrent publishers (processes, machines) each fill their own temporary; the first rename wins and the
    others drop theirs, so a reader sees either no folder or a complete one, never a folder being filled.
    Returns whether this call published it. ``folder`` must not exist already (callers check its marker file).
    """
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{folder.name}.{temp_tag()}.", dir=folder.parent))
    try:
        fill(tmp)
        os.chmod(tmp, 0o777 & ~_umask())
        try:
            os.rename(tmp, folder)  # fails when another publisher's complete folder is already there
            return True
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST) or not folder.is_dir():
                raise
            return False
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise_if_disk_full(exc, folder)
        raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def pid_alive(pid: int) -> bool:
    """Whether a process of this id runs on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def remove_stale_temps(folder: Path) -> int:
    """Remove the temporaries in ``folder`` (not below it) left by dead processes of this host (kill -9, a lost
    power supply); those of live processes, and of other hosts, stay. Returns how many were removed."""
    me = temp_tag().split(".")[0]
    removed = 0
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return 0
    for e in entries:
        if not e.name.startswith(".tmp-"):
            continue
        parts = e.name.rsplit(".", 3)
        if len(parts) != 4 or parts[1] != me or not parts[2].isdigit() or pid_alive(int(parts[2])):
            continue
        if e.is_dir() and not e.is_symlink():
            shutil.rmtree(e, ignore_errors=True)
        else:
            e.unlink(missing_ok=True)
        removed += 1
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """0o666 less the process umask (0o644 under umask 022): what ``open()`` would give a new file. ``mkstemp``
    creates 0o600 files, which would make a shared dataset or tile cache unreadable for teammates."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: object) -> None:
    atomic_write_text(path, json.dumps(obj, indent=1, sort_keys=False) + "\n")


class CloseOrAbort:
    """``with`` support for streaming writers: ``close()`` (which publishes the file) when the block completes,
    ``abort()`` (which removes every temporary) when it raises."""

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
