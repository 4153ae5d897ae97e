"""Tile fixtures for the satellite tests: coordinate-encoding tiles and the real SpaceNet image as tiles."""

from __future__ import annotations

import json

import cv2
import numpy as np

from smartdata.tiles.provider import TileProvider
from smartdata.tiles.tile_cutter import cut_tiles, geotiff_lonlat_transform
from smartdata.tiles.tile_math import TileId
from tests.conftest import IMAGERY

cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)


def coordinate_tile_png(tile: TileId, size: int = 256) -> bytes:
    """A PNG whose pixel (i, j) encodes its own global pixel coordinates (X, Y) modulo 4096:
    R = X & 255, G = Y & 255, B = ((X >> 8) & 15) << 4 | ((Y >> 8) & 15)."""
    jj, ii = np.meshgrid(np.arange(size), np.arange(size))
    gx = tile.x * size + jj
    gy = tile.y * size + ii
    rgb = np.stack([gx & 255, gy & 255, (((gx >> 8) & 15) << 4) | ((gy >> 8) & 15)], axis=-1).astype(np.uint8)
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return buf.tobytes()


def decode_coordinates(rgb: np.ndarray, near_x: np.ndarray, near_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global pixel (X, Y) from encoded RGB, unwrapped to the value nearest to (near_x, near_y)."""
    r, g, b = (rgb[..., k].astype(np.int64) for k in range(3))
    mx = r | ((b >> 4) << 8)
    my = g | ((b & 15) << 8)
    x = mx + 4096 * np.round((near_x - mx) / 4096)
    y = my + 4096 * np.round((near_y - my) / 4096)
    return x, y


def coordinate_provider(size: int = 256) -> TileProvider:
    return TileProvider("coords", "test:coordinates", size, "png", lambda t: coordinate_tile_png(t, size))


def spacenet_tiles(tmp_path, zoom: int):
    """The real SpaceNet image and its road mask cut into XYZ folders at ``zoom``."""
    grid = geotiff_lonlat_transform(IMAGERY / "spacenet_vegas_pan_0p3m.tif")
    pan = cv2.imread(str(IMAGERY / "spacenet_vegas_pan_0p3m.tif"), cv2.IMREAD_UNCHANGED)
    pan8 = np.clip(pan.astype(np.float32) / 2047.0 * 255.0, 0, 255).astype(np.uint8)
    mask = cv2.imread(str(IMAGERY / "spacenet_vegas_road_mask_4m.tif"), cv2.IMREAD_UNCHANGED)
    img_dir, mask_dir = tmp_path / f"img{zoom}", tmp_path / f"mask{zoom}"
    cut_tiles(pan8, grid, zoom, img_dir, "jpg")
    cut_tiles(mask, grid, zoom, mask_dir, "png", interpolation=cv2.INTER_NEAREST)
    roads = json.loads((IMAGERY / "spacenet_vegas_roads.geojson").read_text())
    lines = [np.array(f["geometry"]["coordinates"])[:, :2] for f in roads["features"]]
    return img_dir, mask_dir, lines, grid
