"""Coordinates checked at the edge (command line, frames files, pipelines), before any maths can fail on them.

Latitudes lie in [−85.05, 85.05] (web-mercator tiles end there, and every source we read is tiled or local),
longitudes in [−180, 180], headings are finite. The error names the value and where it came from.
"""

from __future__ import annotations

import math

from ..errors import ConfigError

MAX_LAT_DEG = 85.05112878  # web mercator's edge: atan(sinh(π))


def check_lat_lon(lat_deg: float, lon_deg: float, where: str = "--lat/--lon") -> None:
    if not (math.isfinite(lat_deg) and -MAX_LAT_DEG <= lat_deg <= MAX_LAT_DEG):
        raise ConfigError(f"{where}: latitude {lat_deg} is outside [−{MAX_LAT_DEG:.2f}, {MAX_LAT_DEG:.2f}] degrees")
    if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
        raise ConfigError(f"{where}: longitude {lon_deg} is outside [−180, 180] degrees")


def check_heading(heading: float, where: str = "--heading-enu-deg") -> None:
    if not math.isfinite(heading):
        raise ConfigError(f"{where}: heading {heading} is not a finite number")


def check_pose(lat_deg: float, lon_deg: float, heading: float, where: str) -> None:
    check_lat_lon(lat_deg, lon_deg, where)
    check_heading(heading, where)
