"""Web-mercator (EPSG:3857) tile math at zoom z with T-pixel tiles.

Global pixel coordinates (continuous; pixel i covers [i, i + 1), its centre is i + ½):

    X = (lon + 180) / 360 · 2^z · T
    Y = (1 − ln(tan φ + sec φ) / π) / 2 · 2^z · T          (y grows southwards)

Tile (x, y) covers X ∈ [x·T, (x+1)·T), Y ∈ [y·T, (y+1)·T). TMS rows count from the south: y_tms = 2^z − 1 − y.
Ground resolution: 2π·6378137 · cos φ / (2^z · T) metres per pixel (0.119 m at z20, 256 px, 30.3° N).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

EARTH_RADIUS_M = 6378137.0
MAX_LAT_DEG = 85.0511287798066


class TileId(NamedTuple):
    """An XYZ tile: zoom ``z``, column ``x`` (from the west), row ``y`` (from the north)."""

    z: int
    x: int
    y: int


def lonlat_to_global_px(
    lon_deg: npt.ArrayLike, lat_deg: npt.ArrayLike, zoom: int, tile_size_px: int = 256
) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y) global pixel coordinates (float64 arrays or scalars)."""
    lat = np.clip(np.asarray(lat_deg, dtype=np.float64), -MAX_LAT_DEG, MAX_LAT_DEG)
    scale = (2.0**zoom) * tile_size_px
    x = (np.asarray(lon_deg, dtype=np.float64) + 180.0) / 360.0 * scale
    phi = np.radians(lat)
    y = (1.0 - np.log(np.tan(phi) + 1.0 / np.cos(phi)) / math.pi) / 2.0 * scale
    return x, y


def global_px_to_lonlat(
    x_px: npt.ArrayLike, y_px: npt.ArrayLike, zoom: int, tile_size_px: int = 256
) -> tuple[np.ndarray, np.ndarray]:
    """(lon, lat) degrees of global pixel coordinates (float64 arrays or scalars)."""
    scale = (2.0**zoom) * tile_size_px
    lon = np.asarray(x_px, dtype=np.float64) / scale * 360.0 - 180.0
    n = math.pi * (1.0 - 2.0 * np.asarray(y_px, dtype=np.float64) / scale)
    lat = np.degrees(np.arctan(np.sinh(n)))
    return lon, lat


def ground_resolution_m_per_px(lat_deg: float, zoom: int, tile_size_px: int = 256) -> float:
    return 2 * math.pi * EARTH_RADIUS_M * math.cos(math.radians(lat_deg)) / ((2.0**zoom) * tile_size_px)


def tiles_for_px_box(
    x_min: float, y_min: float, x_max: float, y_max: float, zoom: int, tile_size_px: int = 256
) -> list[TileId]:
    """Tiles covering a global-pixel box, row-major from the north-west."""
    n = 2**zoom
    tx0, tx1 = int(math.floor(x_min / tile_size_px)), int(math.floor(x_max / tile_size_px))
    ty0, ty1 = max(0, int(math.floor(y_min / tile_size_px))), min(n - 1, int(math.floor(y_max / tile_size_px)))
    return [TileId(zoom, tx % n, ty) for ty in range(ty0, ty1 + 1) for tx in range(tx0, tx1 + 1)]


def quadkey(tile: TileId) -> str:
    digits = []
    for i in range(tile.z, 0, -1):
        d = 0
        mask = 1 << (i - 1)
        if tile.x & mask:
            d += 1
        if tile.y & mask:
            d += 2
        digits.append(str(d))
    return "".join(digits)


def tms_row(tile: TileId) -> int:
    return (2**tile.z) - 1 - tile.y
