"""Georegistered BEV crops cut from georeferenced images (``smartdata/orthophoto``), by the tiles' own path.

For a pose and a ``BEVGrid``, each image of the mosaic whose WGS84 box meets the crop's footprint gets the
affine of ``crop_affine.fit_affine_dst_to_src`` through its own exact WGS84 → pixel map (pyproj, then the
inverse of its world-file / GeoTIFF affine); the window of its pixels under the footprint (2 px margin) is
warped once (``crop_affine.warp_to_grid``), as the web-mercator tiles are. Where images meet, each output
pixel takes the first image (in file-name order) whose area holds that pixel's centre; neighbours thus compose
one crop across their seam.

A crop must lie wholly on the imagery: a frame outside every image, or whose crop reaches past the images'
edge (part of it would be no imagery at all), raises :class:`OutsideImagery`, a ``SourceError``: the build
skips that frame with the reason.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ..errors import SourceError
from ..orthophoto.image_pixels import ImagePixels
from ..orthophoto.mosaic import OrthoImage, OrthoMosaic
from .bev_grid import BEVGrid
from .crop_affine import fit_affine_dst_to_src, footprint_src_px, warp_to_grid
from .ego_geodesy import ego_to_lonlat

WINDOW_MARGIN_PX = 2


class OutsideImagery(SourceError):
    """The crop of a frame is not wholly covered by the images of an orthophoto source."""


class OrthophotoCropper:
    def __init__(self, mosaic: OrthoMosaic, grid: BEVGrid | None = None, interpolation: int = cv2.INTER_LINEAR) -> None:
        self.mosaic = mosaic
        self.grid = grid or BEVGrid()
        self.interpolation = interpolation
        self._corners = np.array(self.grid.region.corners_xy())
        h, w = self.grid.height_px, self.grid.width_px
        self._rr, self._cc = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
        self._pixels: dict[Path, ImagePixels] = {}  # per image: memory map or the shared decoded cache

    def images_for(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> list[OrthoImage]:
        """The images whose WGS84 box meets the crop's footprint."""
        lon, lat = ego_to_lonlat(self._corners[:, 0], self._corners[:, 1], lat_deg, lon_deg, heading_enu_rad)
        return self.mosaic.covering(float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max()))

    def crop(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> np.ndarray:
        """RGB ``[H, W, 3]`` uint8 in the BEV convention (:class:`OutsideImagery` unless wholly covered)."""
        h, w = self.grid.height_px, self.grid.width_px
        out = np.zeros((h, w, 3), dtype=np.uint8)
        filled = np.zeros((h, w), dtype=bool)
        for image in self.images_for(lat_deg, lon_deg, heading_enu_rad):
            to_px = image.georef.lonlat_to_px
            sx, sy = footprint_src_px(self.grid, to_px, lat_deg, lon_deg, heading_enu_rad)
            x0 = max(0, int(math.floor(sx.min())) - WINDOW_MARGIN_PX)
            y0 = max(0, int(math.floor(sy.min())) - WINDOW_MARGIN_PX)
            x1 = min(image.width_px, int(math.ceil(sx.max())) + WINDOW_MARGIN_PX)
            y1 = min(image.height_px, int(math.ceil(sy.max())) + WINDOW_MARGIN_PX)
            if x1 <= x0 or y1 <= y0:
                continue
            m = fit_affine_dst_to_src(self.grid, to_px, lat_deg, lon_deg, heading_enu_rad)
            X = m[0, 0] * self._cc + m[0, 1] * self._rr + m[0, 2]  # source pixel coordinate of each output centre
            Y = m[1, 0] * self._cc + m[1, 1] * self._rr + m[1, 2]
            inside = (X >= 0) & (X < image.width_px) & (Y >= 0) & (Y < image.height_px) & ~filled
            if not inside.any():
                continue
            if image.path not in self._pixels:
                self._pixels[image.path] = image.pixels()
            window = self._pixels[image.path].window(x0, y0, x1, y1)
            warped = warp_to_grid(window, m, (x0, y0), self.grid, self.interpolation)
            out[inside] = warped[inside]
            filled |= inside
        covered = float(filled.mean())
        if covered == 0.0:
            raise OutsideImagery(
                f"frame at lat {lat_deg:.7f}, lon {lon_deg:.7f} lies outside every image of {self.mosaic.label}"
            )
        if covered < 1.0:
            raise OutsideImagery(
                f"the crop at lat {lat_deg:.7f}, lon {lon_deg:.7f} reaches past the edge of {self.mosaic.label} "
                f"({100.0 * covered:.1f} % of it has imagery)"
            )
        return out
