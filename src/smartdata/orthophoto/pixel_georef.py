"""One image's pixels ↔ the earth: an affine map onto a CRS (any pyproj knows), then pyproj to WGS84.

Pixel coordinates are continuous, as everywhere in the crop code (``raster/crop_affine.py``): X to the right,
Y down, pixel (i, j) covers [i, i + 1) × [j, j + 1) and its centre is (i + ½, j + ½). The map onto the CRS is

    x = a·X + b·Y + c,    y = d·X + e·Y + f        (CRS units: metres, feet or degrees)

GDAL's geotransform is (c, a, b, f, d, e). A world file's six numbers (A, D, B, E, C, F) name the *centre* of
the upper-left pixel, so c = C − (A + B)/2 and f = F − (D + E)/2. WGS84 ↔ CRS goes through pyproj with
``always_xy`` (longitude first, whatever the CRS's axis order), exactly: no local approximation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Transformer


@dataclass(frozen=True)
class PixelGeoreference:
    """``(x, y) = (a·X + b·Y + c, d·X + e·Y + f)`` in ``crs``; ValueError when the affine cannot be inverted."""

    a: float
    b: float
    c: float
    d: float
    e: float
    f: float
    crs: CRS = field(compare=False)
    _to_crs: Transformer = field(init=False, repr=False, compare=False)
    _to_wgs84: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        values = (self.a, self.b, self.c, self.d, self.e, self.f)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"the pixel-to-map affine has a non-finite number: {values}")
        if abs(self.a * self.e - self.b * self.d) <= 1e-30:
            raise ValueError(f"the pixel-to-map affine is degenerate (zero pixel size or collinear axes): {values}")
        object.__setattr__(self, "_to_crs", Transformer.from_crs("EPSG:4326", self.crs, always_xy=True))
        object.__setattr__(self, "_to_wgs84", Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True))

    @classmethod
    def from_world_file(cls, A: float, D: float, B: float, E: float, C: float, F: float, crs: CRS) -> PixelGeoreference:
        """The six numbers of a world file, in file order (upper-left pixel *centre*)."""
        return cls(A, B, C - 0.5 * (A + B), D, E, F - 0.5 * (D + E), crs)

    def px_to_crs(self, x_px: npt.ArrayLike, y_px: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        X, Y = np.asarray(x_px, dtype=np.float64), np.asarray(y_px, dtype=np.float64)
        return self.a * X + self.b * Y + self.c, self.d * X + self.e * Y + self.f

    def crs_to_px(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        u = np.asarray(x, dtype=np.float64) - self.c
        v = np.asarray(y, dtype=np.float64) - self.f
        det = self.a * self.e - self.b * self.d
        return (self.e * u - self.b * v) / det, (-self.d * u + self.a * v) / det

    def lonlat_to_px(self, lon_deg: npt.ArrayLike, lat_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel coordinates (X, Y) of WGS84 points."""
        x, y = self._to_crs.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return self.crs_to_px(x, y)

    def px_to_lonlat(self, x_px: npt.ArrayLike, y_px: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lon_deg, lat_deg) of continuous pixel coordinates."""
        x, y = self.px_to_crs(x_px, y_px)
        lon, lat = self._to_wgs84.transform(x, y)
        return np.asarray(lon), np.asarray(lat)

    def crs_name(self) -> str:
        epsg = self.crs.to_epsg()
        return f"EPSG:{epsg}" if epsg is not None else self.crs.name
