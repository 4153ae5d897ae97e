"""The one error class of the HD-map readers: a map file that cannot become a lane-segment map."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputFileError


class HDMapError(InputFileError):
    """An HD map (Lanelet2, OpenDRIVE, Apollo) is missing, malformed or holds no usable lanes.

    ``str(error)`` is ``"<path>: <problem>"``, one line.
    """


def map_bytes(path: str | Path, data: bytes | None = None) -> tuple[Path, bytes]:
    """(path, the file's bytes): ``data`` when the caller has read them already, else the file's content."""
    p = Path(path)
    if data is None:
        if not p.is_file():
            raise HDMapError(p, "map file not found")
        data = p.read_bytes()
    return p, data
