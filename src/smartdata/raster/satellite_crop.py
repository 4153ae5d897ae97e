"""Georegistered satellite crops in the BEV convention: tiles → mosaic → one affine warp.

For a pose (lat, lon, ENU heading) and a ``BEVGrid``:

1. control points: a 3 × 3 lattice of output pixel centres → ego (x, y) → WGS84 (geodesic, exact) →
   global web-mercator pixels at the zoom (exact formulas of ``tile_math``);
2. one affine map (least squares through the control points) from output pixel indices to mosaic
   pixel coordinates. Grid convergence and the cos(lat) scale of web mercator are in it by construction;
   the residual of the affine fit over 100 m is far below a millimetre (``crop_affine.py``: the same fit
   and warp cut the crops of georeferenced images, ``orthophoto_crop.py``);
3. the tiles covering the rotated region are decoded (an LRU keeps recent ones, so consecutive frames
   of a log decode each tile once), stitched, and warped once with OpenCV (inverse map).

Pixel conventions: global pixel coordinate X covers pixel floor(X); its centre X = i + ½ is OpenCV
sample coordinate i in the mosaic.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from ..errors import SourceError
from ..tiles.image_check import decode_tile
from ..tiles.provider import TileProvider
from ..tiles.tile_math import TileId, lonlat_to_global_px, tiles_for_px_box
from .bev_grid import BEVGrid
from .crop_affine import fit_affine_dst_to_src, warp_to_grid
from .ego_geodesy import ego_to_lonlat


class DecodedTileLRU:
    def __init__(self, capacity: int = 256) -> None:
        self.capacity = capacity
        self._items: OrderedDict[TileId, np.ndarray] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, tile: TileId, load: Callable[[TileId], np.ndarray]) -> np.ndarray:
        img = self._items.get(tile)
        if img is not None:
            self._items.move_to_end(tile)
            self.hits += 1
            return img
        self.misses += 1
        img = load(tile)
        self._items[tile] = img
        if len(self._items) > self.capacity:
            self._items.popitem(last=False)
        return img


class SatelliteCropper:
    def __init__(
        self,
        provider: TileProvider,
        zoom: int = 20,
        grid: BEVGrid | None = None,
        lru_tiles: int = 256,
        interpolation: int = cv2.INTER_LINEAR,
    ) -> None:
        self.provider = provider
        self.zoom = zoom
        self.grid = grid or BEVGrid()
        self.interpolation = interpolation
        self.lru = DecodedTileLRU(lru_tiles)
        reg = self.grid.region
        self._corners = np.array(reg.corners_xy())

    def _decode(self, tile: TileId) -> np.ndarray:
        data = self.provider.read(tile)
        img = decode_tile(data, self.provider.tile_size_px)
        if img is None:
            raise SourceError(
                f"tile {tile.z}/{tile.x}/{tile.y} of {self.provider.label} is not a valid "
                f"{self.provider.tile_size_px}-px image"
            )
        return img

    def _global_px(
        self, x: npt.ArrayLike, y: npt.ArrayLike, lat: float, lon: float, heading: float
    ) -> tuple[np.ndarray, np.ndarray]:
        lo, la = ego_to_lonlat(x, y, lat, lon, heading)
        return lonlat_to_global_px(lo, la, self.zoom, self.provider.tile_size_px)

    def tiles_for(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> list[TileId]:
        gx, gy = self._global_px(self._corners[:, 0], self._corners[:, 1], lat_deg, lon_deg, heading_enu_rad)
        return tiles_for_px_box(
            gx.min() - 2, gy.min() - 2, gx.max() + 2, gy.max() + 2, self.zoom, self.provider.tile_size_px
        )

    def affine_dst_to_global(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> np.ndarray:
        """``[2, 3]``: output pixel index (c, r, 1) → global pixel coordinate (X, Y) of its centre."""
        return fit_affine_dst_to_src(self.grid, self._lonlat_to_global_px, lat_deg, lon_deg, heading_enu_rad)

    def _lonlat_to_global_px(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return lonlat_to_global_px(lon, lat, self.zoom, self.provider.tile_size_px)

    def crop(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> np.ndarray:
        """RGB ``[H, W, 3]`` uint8 in the BEV convention."""
        tiles = self.tiles_for(lat_deg, lon_deg, heading_enu_rad)
        t = self.provider.tile_size_px
        xs = sorted({k.x for k in tiles})
        ys = sorted({k.y for k in tiles})
        mosaic = np.zeros((len(ys) * t, len(xs) * t, 3), dtype=np.uint8)
        for k in tiles:
            i, j = ys.index(k.y), xs.index(k.x)
            mosaic[i * t : (i + 1) * t, j * t : (j + 1) * t] = self.lru.get(k, self._decode)
        m = self.affine_dst_to_global(lat_deg, lon_deg, heading_enu_rad)
        return warp_to_grid(mosaic, m, (xs[0] * t, ys[0] * t), self.grid, self.interpolation)


def write_rgb_png(path: str | Path, rgb: np.ndarray) -> None:
    from ..atomic import atomic_write_bytes

    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise SourceError(f"could not encode {path} as PNG")
    atomic_write_bytes(path, buf.tobytes())


def encode_rgb_jpeg(rgb: np.ndarray, quality: int = 90) -> bytes:
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise SourceError("could not encode a JPEG")
    return buf.tobytes()
