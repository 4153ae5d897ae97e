"""The tile cache: ``cache/tiles/<source>/<z>/<x>/<y>.<ext>``.

Atomic writes (temporary file + rename) make it safe for parallel workers; entries are verified on read
(complete image, expected size) and a corrupt entry is removed and counted, never returned. Statistics:
hits, misses, bytes read and written, corrupt entries dropped.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write_bytes
from .image_check import looks_complete
from .tile_math import TileId


@dataclass
class CacheStats:
    hits: int = 0
    misses: int = 0
    bytes_read: int = 0
    bytes_written: int = 0
    corrupt_dropped: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class TileCache:
    def __init__(self, root: str | Path, source_name: str, ext: str) -> None:
        if "/" in source_name or ".." in source_name:
            raise ValueError(f"bad source name for a cache folder: {source_name!r}")
        self.folder = Path(root) / "tiles" / source_name
        self.ext = ext
        self.stats = CacheStats()
        self._lock = threading.Lock()

    def path_for(self, tile: TileId) -> Path:
        return self.folder / str(tile.z) / str(tile.x) / f"{tile.y}.{self.ext}"

    def get(self, tile: TileId) -> bytes | None:
        p = self.path_for(tile)
        try:
            data = p.read_bytes()
        except FileNotFoundError:
            with self._lock:
                self.stats.misses += 1
            return None
        if not looks_complete(data):
            p.unlink(missing_ok=True)
            with self._lock:
                self.stats.corrupt_dropped += 1
                self.stats.misses += 1
            return None
        with self._lock:
            self.stats.hits += 1
            self.stats.bytes_read += len(data)
        return data

    def has(self, tile: TileId) -> bool:
        return self.path_for(tile).is_file()

    def put(self, tile: TileId, data: bytes) -> None:
        atomic_write_bytes(self.path_for(tile), data)
        with self._lock:
            self.stats.bytes_written += len(data)
