"""Cutting a georeferenced image into web-mercator XYZ tiles (for offline sources and tests).

The image is described by a function from global tile pixel centres to image pixel coordinates; for an
EPSG:4326 GeoTIFF (``geotiff_lonlat_transform``) that is col = (lon − lon₀)/Δlon − ½, row = (lat₀ − lat)/Δlat − ½.
Each output pixel samples the image bilinearly (``cv2.remap``); pixels outside the image are black.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from ..atomic import atomic_write_bytes
from ..errors import InputFileError
from .tile_math import TileId, global_px_to_lonlat, lonlat_to_global_px, tiles_for_px_box


@dataclass(frozen=True)
class LonLatGrid:
    """An EPSG:4326 raster: pixel (row, col) has its top-left corner at (lon₀ + col·Δlon, lat₀ − row·Δlat)."""

    lon0_deg: float
    lat0_deg: float
    dlon_deg: float
    dlat_deg: float
    width_px: int
    height_px: int

    def lonlat_to_pixel(self, lon: npt.ArrayLike, lat: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        return (np.asarray(lon) - self.lon0_deg) / self.dlon_deg - 0.5, (
            self.lat0_deg - np.asarray(lat)
        ) / self.dlat_deg - 0.5

    def bounds(self) -> tuple[float, float, float, float]:
        return (
            self.lon0_deg,
            self.lat0_deg - self.height_px * self.dlat_deg,
            self.lon0_deg + self.width_px * self.dlon_deg,
            self.lat0_deg,
        )


def geotiff_lonlat_transform(path: str | Path) -> LonLatGrid:
    """Read ModelPixelScale / ModelTiepoint of a north-up EPSG:4326 GeoTIFF (no GDAL needed)."""
    p = Path(path)
    data = p.read_bytes()
    if data[:4] not in (b"II*\x00", b"MM\x00*"):
        raise InputFileError(p, "not a TIFF file")
    e = "<" if data[:2] == b"II" else ">"
    (ifd,) = struct.unpack(e + "I", data[4:8])
    (n,) = struct.unpack(e + "H", data[ifd : ifd + 2])
    tags: dict[int, tuple[int, int, int]] = {}  # tag → (type, count, value or offset)
    for k in range(n):
        tag, typ, count, value = struct.unpack(e + "HHII", data[ifd + 2 + 12 * k : ifd + 14 + 12 * k])
        tags[tag] = (typ, count, value)

    def doubles(tag: int) -> tuple[float, ...]:
        typ, count, off = tags[tag]
        return struct.unpack(e + "d" * count, data[off : off + 8 * count])

    def scalar(tag: int) -> int:
        typ, count, value = tags[tag]
        return value if typ == 4 else value & 0xFFFF if e == "<" else value >> 16

    if 33550 not in tags or 33922 not in tags:
        raise InputFileError(p, "GeoTIFF has no ModelPixelScale/ModelTiepoint tags")
    sx, sy, _ = doubles(33550)
    i, j, _, x, y, _ = doubles(33922)[:6]
    return LonLatGrid(x - i * sx, y + j * sy, sx, sy, scalar(256), scalar(257))


def cut_tiles(
    image: np.ndarray,
    grid: LonLatGrid,
    zoom: int,
    out_dir: str | Path,
    ext: str = "jpg",
    tile_size_px: int = 256,
    jpeg_quality: int = 90,
    interpolation: int = cv2.INTER_LINEAR,
) -> list[TileId]:
    """Write every tile of ``zoom`` touching the image to ``out_dir/<z>/<x>/<y>.<ext>``; returns the tiles."""
    lon_min, lat_min, lon_max, lat_max = grid.bounds()
    x0, y0 = lonlat_to_global_px(lon_min, lat_max, zoom, tile_size_px)
    x1, y1 = lonlat_to_global_px(lon_max, lat_min, zoom, tile_size_px)
    tiles = tiles_for_px_box(float(x0), float(y0), float(x1), float(y1), zoom, tile_size_px)
    jj, ii = np.meshgrid(np.arange(tile_size_px) + 0.5, np.arange(tile_size_px) + 0.5)
    for t in tiles:
        lon, lat = global_px_to_lonlat(t.x * tile_size_px + jj, t.y * tile_size_px + ii, zoom, tile_size_px)
        col, row = grid.lonlat_to_pixel(lon, lat)
        tile = cv2.remap(
            image,
            col.astype(np.float32),
            row.astype(np.float32),
            interpolation,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        if tile.ndim == 2:
            tile = cv2.cvtColor(tile, cv2.COLOR_GRAY2BGR)
        params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if ext == "jpg" else []
        ok, buf = cv2.imencode(f".{ext}", tile, params)
        if not ok:
            raise ValueError(f"cannot encode tile as {ext}")
        atomic_write_bytes(Path(out_dir) / str(t.z) / str(t.x) / f"{t.y}.{ext}", buf.tobytes())
    return tiles
