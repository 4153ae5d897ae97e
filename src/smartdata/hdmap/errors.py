"""The one error class of the HD-map readers: a map file that cannot become a lane-segment map."""

from __future__ import annotations

from ..errors import InputFileError


class HDMapError(InputFileError):
    """An HD map (Lanelet2, OpenDRIVE, Apollo) is missing, malformed or holds no usable lanes.

    ``str(error)`` is ``"<path>: <problem>"``, one line.
    """
