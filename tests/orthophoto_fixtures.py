"""Generated georeferenced images for the orthophoto tests: pixels that encode their own coordinates.

Pixel (column i, row j) of a coordinate image holds (i + x0, j + y0) modulo 4096 in the encoding of
``sat_fixtures.coordinate_tile_png`` (R = X & 255, G = Y & 255, B = high nibbles), so a crop sampled with
nearest-neighbour interpolation says, per output pixel, which source pixel it took. Written losslessly (PNG,
TIFF) with a world file + ``.prj`` or GeoTIFF tags, in EPSG:4326 or a UTM CRS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile
from pyproj import CRS, Transformer

WGS84_PRJ = CRS.from_epsg(4326).to_wkt("WKT1_ESRI")
M_PER_DEG_LAT = 110_574.0  # near enough for building test images; the tests read the exact georeference back


def coordinate_image(width_px: int, height_px: int, x0: int = 0, y0: int = 0) -> np.ndarray:
    """RGB uint8 ``[H, W, 3]`` whose pixel (i, j) encodes (i + x0, j + y0) modulo 4096."""
    jj, ii = np.meshgrid(np.arange(height_px) + y0, np.arange(width_px) + x0, indexing="ij")
    return np.stack([ii & 255, jj & 255, (((ii >> 8) & 15) << 4) | ((jj >> 8) & 15)], axis=-1).astype(np.uint8)


@dataclass(frozen=True)
class World:
    """World-file numbers (A, D, B, E, C, F) and the CRS they are in."""

    A: float
    D: float
    B: float
    E: float
    C: float
    F: float
    crs: CRS

    def px_to_crs(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel coordinates (pixel i covers [i, i + 1)) → CRS, written out independently."""
        return (
            self.C + self.A * (X - 0.5) + self.B * (Y - 0.5),
            self.F + self.D * (X - 0.5) + self.E * (Y - 0.5),
        )

    def lonlat_to_px(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = Transformer.from_crs("EPSG:4326", self.crs, always_xy=True).transform(lon, lat)
        m = np.array([[self.A, self.B], [self.D, self.E]])
        uv = np.linalg.solve(m, np.stack([np.asarray(x) - self.C, np.asarray(y) - self.F]).reshape(2, -1))
        return uv[0].reshape(np.shape(x)) + 0.5, uv[1].reshape(np.shape(y)) + 0.5


def wgs84_world(lat: float, lon: float, res_m: float, width_px: int, height_px: int) -> World:
    """A north-up EPSG:4326 image of ``res_m`` pixels centred on (lat, lon)."""
    dlat = res_m / M_PER_DEG_LAT
    dlon = res_m / (M_PER_DEG_LAT * math.cos(math.radians(lat)))
    west, north = lon - 0.5 * width_px * dlon, lat + 0.5 * height_px * dlat
    return World(dlon, 0.0, 0.0, -dlat, west + 0.5 * dlon, north - 0.5 * dlat, CRS.from_epsg(4326))


def utm_world(lat: float, lon: float, res_m: float, width_px: int, height_px: int, rotation_deg: float = 0.0) -> World:
    """A UTM image of ``res_m`` pixels centred on (lat, lon), its columns rotated by ``rotation_deg``."""
    zone = int((lon + 180) // 6) + 1
    crs = CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)
    e0, n0 = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
    t = math.radians(rotation_deg)
    A, D = res_m * math.cos(t), res_m * math.sin(t)  # one column step
    B, E = res_m * math.sin(t), -res_m * math.cos(t)  # one row step (down)
    cx, cy = 0.5 * width_px - 0.5, 0.5 * height_px - 0.5  # the centre pixel, from the upper-left pixel's centre
    return World(A, D, B, E, e0 - A * cx - B * cy, n0 - D * cx - E * cy, crs)


def write_world_image(path: Path, rgb: np.ndarray, world: World, prj: str | None = None) -> Path:
    """``path`` (PNG or JPEG) with its world file (``.pgw`` / ``.jgw``) and ``.prj`` beside it."""
    ok, buf = cv2.imencode(path.suffix, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 98])
    assert ok
    path.write_bytes(buf.tobytes())
    ext = path.suffix.lstrip(".")
    numbers = (world.A, world.D, world.B, world.E, world.C, world.F)
    path.with_suffix(f".{ext[0]}{ext[-1]}w").write_text("".join(f"{v!r}\n" for v in numbers))
    path.with_suffix(".prj").write_text(prj if prj is not None else world.crs.to_wkt("WKT1_ESRI"))
    return path


def write_geotiff(path: Path, rgb: np.ndarray, world: World, pixel_is_point: bool = False, compress: bool = False):
    """A north-up GeoTIFF (tiepoint + pixel scale, EPSG code in the geokeys) of the same georeference."""
    assert world.B == 0.0 and world.D == 0.0
    sx, sy = world.A, -world.E
    x0, y0 = world.C - 0.5 * sx, world.F + 0.5 * sy  # corner of the upper-left pixel
    if pixel_is_point:
        x0, y0 = world.C, world.F  # raster (0, 0) is the centre of the upper-left pixel
    epsg = world.crs.to_epsg()
    geographic = world.crs.is_geographic
    keys = [1, 1, 0, 3, 1024, 0, 1, 2 if geographic else 1, 1025, 0, 1, 2 if pixel_is_point else 1]
    keys += [2048 if geographic else 3072, 0, 1, epsg]
    tifffile.imwrite(
        path,
        rgb,
        photometric="rgb",
        compression="zlib" if compress else None,
        extratags=[
            (33550, "d", 3, (sx, sy, 0.0)),
            (33922, "d", 6, (0.0, 0.0, 0.0, x0, y0, 0.0)),
            (34735, "H", len(keys), tuple(keys)),
        ],
    )
    return path
