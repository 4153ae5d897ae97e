"""One writer per folder: a lock file holding its owner (pid, host, start time, command), locked with ``flock``.

* The kernel holds the lock for the owner's open file: a process that dies in any way (kill -9 included) lets go
  of it at once, so a lock file left behind is stale by construction and the next writer takes it over. On NFS
  the Linux client turns ``flock`` into a server-side lock, so writers on several machines exclude each other.
* Where the filesystem offers no locks (``ENOLCK``, ``EOPNOTSUPP``), the owner recorded in the file decides: a
  lock of a process that is no longer running on this host is stale; one of another host is held.
* A refused writer gets :class:`FolderBusyError`: which folder, who holds it (pid, host, since when) and what to
  do. ``release()`` removes the file (the folder too, when the lock created it and it stayed empty).

Forked children (worker pools) share the lock with their parent, which is what a build's workers need.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from .atomic import pid_alive, raise_if_disk_full
from .errors import FolderBusyError, InputFileError

NO_LOCKS = {errno.ENOLCK, errno.EOPNOTSUPP, getattr(errno, "ENOTSUP", errno.EOPNOTSUPP)}


@dataclass(frozen=True)
class LockOwner:
    pid: int
    host: str
    started_utc: str
    command: str

    @staticmethod
    def me() -> "LockOwner":
        started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        return LockOwner(os.getpid(), socket.gethostname(), started, " ".join(sys.argv[:3])[:200])

    def describe(self) -> str:
        return f"pid {self.pid} on {self.host} since {self.started_utc}"


def read_owner(path: Path) -> LockOwner | None:
    try:
        d = json.loads(path.read_text())
        return LockOwner(int(d["pid"]), str(d["host"]), str(d["started_utc"]), str(d.get("command", "")))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def owner_is_gone(owner: LockOwner | None) -> bool:
    """A recorded owner that certainly no longer runs (same host, no such pid); other hosts cannot be told."""
    return owner is not None and owner.host == socket.gethostname() and not pid_alive(owner.pid)


class FolderLock:
    """``with FolderLock(folder, "run.lock", "a training run"):`` — or ``acquire()`` / ``release()``."""

    def __init__(self, folder: str | Path, name: str, what: str) -> None:
        self.folder = Path(folder)
        self.path = self.folder / name
        self.what = what
        self._fd: int | None = None
        self._made_folder = False

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "FolderLock":
        if self._fd is not None:
            return self
        try:
            return self._acquire()
        except PermissionError:
            raise InputFileError(
                self.folder, f"cannot write here (permission denied, {self.path.name}); choose a writable folder"
            ) from None
        except OSError as exc:
            raise_if_disk_full(exc, self.path)
            raise

    def _acquire(self) -> "FolderLock":
        if not self.folder.exists():
            self.folder.mkdir(parents=True, exist_ok=True)
            self._made_folder = True
        for _ in range(20):  # the file may be replaced between open and lock; then try the new one
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                locked = self._try_lock(fd)
            except BaseException:
                os.close(fd)
                raise
            if not locked:
                os.close(fd)
                self._refuse()
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the previous owner removed the file after we opened it: lock the current one
                os.close(fd)
                continue
            owner = json.dumps(asdict(LockOwner.me())).encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, owner + b"\n", 0)
            os.fsync(fd)
            self._fd = fd
            return self
        raise FolderBusyError(f"{self.path}: could not take the lock (the file keeps changing); retry")

    def _try_lock(self, fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False
        except OSError as exc:
            if exc.errno not in NO_LOCKS:
                raise
        owner = read_owner(self.path)  # no locks on this filesystem: trust the recorded owner
        return owner is None or owner_is_gone(owner) or owner.pid == os.getpid()

    def _refuse(self) -> None:
        owner = read_owner(self.path)
        who = owner.describe() if owner else "another process"
        raise FolderBusyError(
            f"{self.folder}: {self.what} is already writing here ({who}, lock {self.path.name}); wait for it to "
            "end or stop it, or choose another folder"
        )

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            if os.fstat(self._fd).st_ino == os.stat(self.path).st_ino:
                self.path.unlink()
        except FileNotFoundError:
            pass
        finally:
            os.close(self._fd)  # lets go of the flock
            self._fd = None
        if self._made_folder:
            try:
                self.folder.rmdir()  # only when empty: a command that stopped before writing leaves no folder
            except OSError:
                pass

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
