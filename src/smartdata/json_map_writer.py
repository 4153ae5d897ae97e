"""A JSON mapping written entry by entry (``smart predict``, ``smart baseline sd``): predictions are never held
in memory for a whole dataset.

``JsonMapWriter`` writes ``{key: value, …}`` with the same bytes as ``json.dumps(mapping, indent=1) + "\\n"``
(what ``atomic.atomic_write_json`` writes), into a temporary file that replaces the target only when the run
completes (``close()``, or leaving the ``with`` block without an exception); an interrupted run leaves nothing,
and a full disk is one ``OutputWriteError`` naming the target (the earlier file of that name is kept).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from . import ctrl_c_latch
from .atomic import CloseOrAbort, default_file_mode, make_temp, raise_if_disk_full


class JsonMapWriter(CloseOrAbort):
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        fd, self._tmp = make_temp(self.path)
        self._fh = os.fdopen(fd, "w", encoding="utf-8")
        self.count = 0

    def write(self, frame_id: str, frame: dict) -> None:
        body = json.dumps(frame, indent=1).replace("\n", "\n ")
        try:
            self._fh.write(("{\n" if self.count == 0 else ",\n") + f" {json.dumps(frame_id)}: {body}")
        except OSError as exc:
            raise_if_disk_full(exc, self.path)
            raise
        self.count += 1

    def close(self) -> None:
        try:
            ctrl_c_latch.raise_if_received()  # a run the user interrupted never replaces the target
            self._fh.write("{}\n" if self.count == 0 else "\n}\n")
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            os.chmod(self._tmp, default_file_mode())
            os.replace(self._tmp, self.path)
        except BaseException as exc:  # a full disk, or Ctrl-C before the rename: no temporary is left
            self.abort()
            raise_if_disk_full(exc, self.path)
            raise

    def abort(self) -> None:
        try:
            self._fh.close()  # flushing the buffer fails again on a full disk: the file is dropped anyway
        except OSError:
            pass
        Path(self._tmp).unlink(missing_ok=True)
