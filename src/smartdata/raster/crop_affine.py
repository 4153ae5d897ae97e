"""The one exact affine of every satellite crop: output pixel index → a source's pixel coordinates.

Every imagery source (web-mercator tiles, a georeferenced image in any CRS) names its pixels by continuous
coordinates (X, Y): pixel i covers [i, i + 1), its centre is i + ½; OpenCV's sample coordinate of that centre
is i. A source only says where a WGS84 point lies in those coordinates (``LonLatToPx``, exact: mercantile's
formulas, pyproj); this module does the rest, the same way for every source:

1. control points: a 3 × 3 lattice of output pixel centres → ego (x, y) → WGS84 (geodesic, exact,
   ``ego_geodesy``) → source pixels;
2. one affine map (least squares through the control points) from output pixel index (c, r, 1) to source
   pixel coordinate (X, Y). Grid convergence, a projection's scale and the cos(lat) of web mercator are in it by
   construction; the residual of the fit over 100 m is far below a millimetre;
3. one warp (OpenCV, inverse map) of the source pixels read around the crop (a window whose top-left pixel is
   ``origin_px``) into the BEV grid.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from .bev_grid import BEVGrid
from .ego_geodesy import ego_to_lonlat

LonLatToPx = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]  # (lon, lat) → (X, Y)


def control_pixels_rc(grid: BEVGrid) -> np.ndarray:
    """``[9, 2]`` (r, c): the corners, edge middles and centre of the output grid (pixel centres)."""
    h, w = grid.height_px, grid.width_px
    rr, cc = np.meshgrid([0.0, (h - 1) / 2, h - 1], [0.0, (w - 1) / 2, w - 1], indexing="ij")
    return np.stack([rr.ravel(), cc.ravel()], axis=1)


def fit_affine_dst_to_src(
    grid: BEVGrid, to_src_px: LonLatToPx, lat_deg: float, lon_deg: float, heading_enu_rad: float
) -> np.ndarray:
    """``[2, 3]``: output pixel index (c, r, 1) → source pixel coordinate (X, Y) of its centre."""
    ctrl_rc = control_pixels_rc(grid)
    x, y = grid.pixel_to_ego(ctrl_rc[:, 0], ctrl_rc[:, 1])
    lon, lat = ego_to_lonlat(x, y, lat_deg, lon_deg, heading_enu_rad)
    sx, sy = to_src_px(lon, lat)
    design = np.stack([ctrl_rc[:, 1], ctrl_rc[:, 0], np.ones(len(ctrl_rc))], axis=1)
    coef, *_ = np.linalg.lstsq(design, np.stack([np.asarray(sx), np.asarray(sy)], axis=1), rcond=None)
    return np.asarray(coef.T)


def footprint_src_px(
    grid: BEVGrid, to_src_px: LonLatToPx, lat_deg: float, lon_deg: float, heading_enu_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """Source pixel coordinates (X, Y) of the four corners of the ego region (``[4]`` each)."""
    corners = np.array(grid.region.corners_xy())
    lon, lat = ego_to_lonlat(corners[:, 0], corners[:, 1], lat_deg, lon_deg, heading_enu_rad)
    sx, sy = to_src_px(lon, lat)
    return np.asarray(sx), np.asarray(sy)


def warp_to_grid(
    src: np.ndarray,
    m_dst_to_src: np.ndarray,
    origin_px: tuple[int, int],
    grid: BEVGrid,
    interpolation: int = cv2.INTER_LINEAR,
    border_mode: int = cv2.BORDER_REPLICATE,
) -> np.ndarray:
    """The BEV crop ``[H, W, C]`` sampled from ``src``, a window of the source whose pixel (0, 0) is source pixel
    ``origin_px`` = (X₀, Y₀); ``m_dst_to_src`` is :func:`fit_affine_dst_to_src`'s map (not modified)."""
    m = np.array(m_dst_to_src, dtype=np.float64)
    m[0, 2] -= origin_px[0] + 0.5
    m[1, 2] -= origin_px[1] + 0.5
    return cv2.warpAffine(
        src,
        m,
        (grid.width_px, grid.height_px),
        flags=interpolation | cv2.WARP_INVERSE_MAP,
        borderMode=border_mode,
    )
