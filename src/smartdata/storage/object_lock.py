"""One writer per dataset on an object store: a lock object holding its owner, as ``folder_lock.py`` on disk.

Object stores have no ``flock``, so the owner recorded in the object decides, as ``FolderLock`` does on a
filesystem without locks: a lock of a process that no longer runs on this host is stale and taken over; a live
one, or one of another host (which cannot be asked), refuses with :class:`FolderBusyError` naming the owner and
the lock's URI to delete when that build is known to be gone. After writing its owner the taker reads the lock
back, so of two builds starting together the later write wins and the other stops (stores without conditional
writes cannot do better; the progress records keep even that case consistent: both would write the same shards).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

from ..errors import FolderBusyError, StorageError
from ..folder_lock import FolderLock, LockOwner, owner_is_gone
from .location import Location
from .object_path import ObjectPath
from .object_writes import put_object


def _owner(path: ObjectPath) -> LockOwner | None:
    try:
        d = json.loads(path.read_text())
        return LockOwner(int(d["pid"]), str(d["host"]), str(d["started_utc"]), str(d.get("command", "")))
    except (StorageError, ValueError, KeyError, TypeError):  # absent, or not written by a build
        return None


class ObjectLock:
    """``with ObjectLock(folder, ".smart-build.lock", "another dataset build"):`` on an object store."""

    def __init__(self, folder: ObjectPath, name: str, what: str) -> None:
        self.folder, self.path, self.what = folder, folder / name, what
        self._me: LockOwner | None = None

    def acquire(self) -> ObjectLock:
        if self._me is not None:
            return self
        me = LockOwner.me()
        if self.path.exists():
            owner = _owner(self.path)
            if owner is not None and not owner_is_gone(owner) and owner.pid != os.getpid():
                self._refuse(owner)
        put_object(self.path, (json.dumps(asdict(me)) + "\n").encode())
        if _owner(self.path) != me:
            self._refuse(_owner(self.path))
        self._me = me
        return self

    def _refuse(self, owner: LockOwner | None) -> None:
        who = owner.describe() if owner else "another process"
        raise FolderBusyError(
            f"{self.folder}: {self.what} is already writing here ({who}, lock {self.path.name}); wait for it to end "
            f"or stop it, or choose another folder (if it is certainly gone, delete {self.path})"
        )

    def release(self) -> None:
        if self._me is None:
            return
        if _owner(self.path) == self._me:
            self.path.unlink(missing_ok=True)
        self._me = None

    def __enter__(self) -> ObjectLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def lock_for(folder: Location, name: str, what: str) -> FolderLock | ObjectLock:
    """The lock of ``folder``: ``flock`` on disk, a lock object on a store."""
    return FolderLock(folder, name, what) if isinstance(folder, Path) else ObjectLock(folder, name, what)
