"""The one exception hierarchy of ``smartdata``.

Every error names what to change: the file and the problem, or the argument and its allowed values.
The command line prints ``str(error)`` on one line and exits with status 2 (1 for internal bugs).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .tiles.tile_math import TileId


class SmartDataError(Exception):
    """Base class of every error this package raises on purpose."""


class InputFileError(SmartDataError):
    """A file is missing, unreadable or does not hold what its format promises (``path``: a local path, a URI or an
    ``ObjectPath``, shown as written)."""

    def __init__(self, path: str | Path | object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class UnknownCityError(SmartDataError):
    """A city name or code that is not one of the six Argoverse 2 cities (or SIM)."""


class ConfigError(SmartDataError):
    """A pipeline setting or command-line argument with a value we cannot use."""


class SourceError(SmartDataError):
    """A data source (OSM, Overpass, tiles) failed in a way that retrying will not fix."""


class NetworkError(SourceError):
    """A network source is unreachable or kept failing after the allowed retries."""

    answer: str = ""  # what the server last answered (the tile fetcher sets it), for the prefetch's summary


class AuthError(SourceError):
    """A server refused our credentials (HTTP 401/403). The token never appears in the message."""


class CacheMissError(SourceError):
    """Cache-only mode was asked for and the item is not in the cache."""

    tile: TileId | None = None  # the missing tile, when a tile (the tile fetcher sets it)


class OutputWriteError(SmartDataError):
    """A file could not be written: the disk is full (ENOSPC, EDQUOT) or the file hit a size limit (EFBIG).

    Raised by every writer of ``smartdata`` with the file's name; the earlier files are left as they were."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class StorageError(SmartDataError):
    """An object store (``s3://``, ``gs://``) refused or failed a request. The message names the URI and what to
    check (credentials, endpoint, anonymous access), never a secret."""


class RegistrationError(SmartDataError):
    """Imagery registration cannot run or cannot be read: a frame without the columns it needs, a crop that does
    not decode, or a ``registration.json`` that is malformed (the message names the file and what to change)."""


class FolderBusyError(SmartDataError):
    """Another live process (a build, a training run) holds the lock of the folder this command would write."""
