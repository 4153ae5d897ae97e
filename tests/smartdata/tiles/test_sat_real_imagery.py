"""Real imagery: the SpaceNet Las Vegas image and its road mask cut into z18–z20 tiles, served over
loopback; the labelled road centrelines projected into the crop lie on road pixels of the cropped mask."""

import math

import cv2
import numpy as np
import pytest

from smartdata.raster.bev_grid import BEVGrid
from smartdata.raster.ego_geodesy import lonlat_to_ego
from smartdata.raster.satellite_crop import SatelliteCropper
from smartdata.tiles.loopback_server import TileServer
from smartdata.tiles.provider import open_tile_provider
from tests.sat_fixtures import spacenet_tiles

CENTER = (36.14038, -115.23172)  # where the east–west and the north–south labelled roads cross


def _on_road_fraction(tmp_path, zoom, heading_deg, offset_m=0.0):
    img_dir, mask_dir, lines, _ = spacenet_tiles(tmp_path, zoom)
    grid = BEVGrid(0.2)
    h = math.radians(heading_deg)
    lat, lon = CENTER
    with (
        TileServer(open_tile_provider(str(img_dir)), "jpg") as img_srv,
        TileServer(open_tile_provider(str(mask_dir)), "png") as mask_srv,
    ):
        img = SatelliteCropper(open_tile_provider(img_srv.url_template, cache_root=tmp_path), zoom, grid).crop(
            lat, lon, h
        )
        mask = SatelliteCropper(
            open_tile_provider(mask_srv.url_template, cache_root=tmp_path), zoom, grid, interpolation=cv2.INTER_NEAREST
        ).crop(lat, lon, h)
    assert img.shape == (500, 250, 3) and img.std() > 10  # real texture, not a blank
    hits, total = 0, 0
    for line in lines:
        steps = [
            max(2, int(np.hypot((b[0] - a[0]) * 90_000, (b[1] - a[1]) * 111_000) / 0.5))
            for a, b in zip(line[:-1], line[1:])
        ]
        dense = np.concatenate(
            [np.linspace(a, b, n, endpoint=False) for a, b, n in zip(line[:-1], line[1:], steps)]
        )  # every ~0.5 m
        x, y = lonlat_to_ego(dense[:, 0], dense[:, 1], lat, lon, h)
        y = y + offset_m
        r, c = grid.ego_to_pixel(x, y)
        r, c = np.floor(r + 0.5).astype(int), np.floor(c + 0.5).astype(int)
        inside = (r >= 0) & (r < grid.height_px) & (c >= 0) & (c < grid.width_px)
        hits += int((mask[r[inside], c[inside], 0] > 127).sum())
        total += int(inside.sum())
    assert total > 200, total
    return hits / total


@pytest.mark.parametrize("zoom", [18, 19, 20])
def test_labelled_roads_lie_on_road_pixels(tmp_path, zoom):
    assert _on_road_fraction(tmp_path, zoom, heading_deg=10.0) >= 0.95


def test_a_lateral_error_is_seen(tmp_path):
    assert _on_road_fraction(tmp_path, 19, heading_deg=10.0, offset_m=4.0) < 0.6
