"""The georeference of a GeoTIFF: its model tags and the EPSG code of its geokeys (read with ``tifffile``).

- Affine: ``ModelTransformationTag`` (34264, a 4 × 4 matrix: x = m₀·I + m₁·J + m₃, y = m₄·I + m₅·J + m₇), else
  ``ModelTiepointTag`` (33922, raster point (i, j) at map point (x, y)) with ``ModelPixelScaleTag`` (33550,
  (sx, sy)): x = x₀ + (I − i)·sx, y = y₀ − (J − j)·sy. Raster coordinates (I, J) are the pixel coordinates of
  ``pixel_georef`` when ``GTRasterTypeGeoKey`` is PixelIsArea (the default); with PixelIsPoint, (0, 0) is the
  centre of the first pixel, so I = X − ½.
- CRS: ``ProjectedCSTypeGeoKey`` (3072), else ``GeographicTypeGeoKey`` (2048), as ``EPSG:<code>``. A ``.prj``
  beside the file wins over both (the way to georeference a user-defined CRS, code 32767).
"""

from __future__ import annotations

from pathlib import Path

import tifffile
from pyproj import CRS
from pyproj.exceptions import CRSError

from ..errors import InputFileError
from .pixel_georef import PixelGeoreference
from .world_file import find_prj, read_prj

MODEL_PIXEL_SCALE = 33550
MODEL_TIEPOINT = 33922
MODEL_TRANSFORMATION = 34264
GEO_KEY_DIRECTORY = 34735
GT_RASTER_TYPE = 1025
GEOGRAPHIC_TYPE = 2048
PROJECTED_CS_TYPE = 3072
PIXEL_IS_POINT = 2
USER_DEFINED = 32767


def geo_keys(directory: tuple[int, ...]) -> dict[int, int]:
    """The short-valued geokeys of a ``GeoKeyDirectoryTag`` (header of 4 shorts, then 4 shorts a key)."""
    keys: dict[int, int] = {}
    n = directory[3] if len(directory) >= 4 else 0
    for k in range(n):
        key_id, location, count, value = directory[4 + 4 * k : 8 + 4 * k]
        if location == 0 and count == 1:  # the value is inline
            keys[int(key_id)] = int(value)
    return keys


def geotiff_georef(path: Path) -> PixelGeoreference | None:
    """The georeference of a GeoTIFF; None when the TIFF has no model tags (a ``.tfw`` may then place it)."""
    try:
        with tifffile.TiffFile(path) as tif:
            tags = {t.code: t.value for t in tif.pages.first.tags.values()}
    except (tifffile.TiffFileError, OSError, ValueError) as exc:
        raise InputFileError(path, f"not a readable TIFF file ({str(exc)[:120]})") from None
    if MODEL_TRANSFORMATION not in tags and MODEL_TIEPOINT not in tags:
        return None
    keys = geo_keys(tuple(tags.get(GEO_KEY_DIRECTORY, ())))
    crs = _crs(path, keys)
    if MODEL_TRANSFORMATION in tags:
        m = [float(v) for v in tags[MODEL_TRANSFORMATION]]
        if len(m) != 16:
            raise InputFileError(path, f"ModelTransformationTag holds {len(m)} numbers, not 16")
        a, b, c, d, e, f = m[0], m[1], m[3], m[4], m[5], m[7]
    else:
        tie = [float(v) for v in tags[MODEL_TIEPOINT]]
        scale = [float(v) for v in tags.get(MODEL_PIXEL_SCALE, ())]
        if len(tie) < 6 or len(scale) < 2:
            raise InputFileError(
                path, "GeoTIFF with a ModelTiepointTag needs a ModelPixelScaleTag (or a ModelTransformationTag)"
            )
        i, j, _, x0, y0, _ = tie[:6]
        sx, sy = scale[:2]
        a, b, c, d, e, f = sx, 0.0, x0 - i * sx, 0.0, -sy, y0 + j * sy
    if keys.get(GT_RASTER_TYPE) == PIXEL_IS_POINT:
        c, f = c - 0.5 * (a + b), f - 0.5 * (d + e)
    try:
        return PixelGeoreference(a, b, c, d, e, f, crs)
    except ValueError as exc:
        raise InputFileError(path, f"unusable GeoTIFF georeference: {exc}") from None


def _crs(path: Path, keys: dict[int, int]) -> CRS:
    prj = find_prj(path)
    if prj is not None:
        return read_prj(prj)
    code = next(
        (keys[k] for k in (PROJECTED_CS_TYPE, GEOGRAPHIC_TYPE) if keys.get(k, USER_DEFINED) != USER_DEFINED), None
    )
    if code is None:
        raise InputFileError(
            path,
            "the GeoTIFF's geokeys name no EPSG code (user-defined or missing CRS): add "
            f"{path.with_suffix('.prj').name} beside it with the CRS as WKT or EPSG:<code>",
        )
    try:
        return CRS.from_epsg(code)
    except CRSError:
        raise InputFileError(path, f"the GeoTIFF names EPSG:{code}, which pyproj does not know") from None
