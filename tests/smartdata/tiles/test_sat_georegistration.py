"""The crop is exact: tiles that encode their own web-mercator coordinates, served over loopback.

Every output pixel of the crop is decoded back to the source pixel it sampled (nearest neighbour) and
compared with where the BEV convention says that output pixel lies, computed independently (UTM + grid
convergence instead of the geodesic route the cropper uses). The error must stay within half an output
pixel at several latitudes and headings; each crop spans several tiles, so tile seams are crossed.
"""

import math

import cv2
import numpy as np
import pytest
from pyproj import Proj, Transformer

from smartdata.raster.bev_grid import BEVGrid
from smartdata.raster.satellite_crop import SatelliteCropper
from smartdata.tiles.loopback_server import TileServer
from smartdata.tiles.provider import open_tile_provider
from smartdata.tiles.tile_math import lonlat_to_global_px
from tests.sat_fixtures import coordinate_provider, decode_coordinates


def utm_ego_to_lonlat(x, y, lat, lon, heading_enu):
    """Independent route: ego → UTM grid (rotating by heading + convergence) → WGS84."""
    zone = int((lon + 180) // 6) + 1
    crs = f"+proj=utm +zone={zone} +{'north' if lat >= 0 else 'south'} +ellps=WGS84 +units=m"
    fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    gamma = math.radians(Proj(crs).get_factors(lon, lat).meridian_convergence)
    e0, n0 = fwd.transform(lon, lat)
    k = Proj(crs).get_factors(lon, lat).meridional_scale
    th = heading_enu + gamma
    e = e0 + k * (x * math.cos(th) - y * math.sin(th))
    n = n0 + k * (x * math.sin(th) + y * math.cos(th))
    return inv.transform(e, n)


POSES = [
    (30.2866527, -97.7448016, 85.44),  # the AV2 Austin sample frame
    (40.4435351, -79.9955979, 18.53),  # the AV2 Pittsburgh sensor log
    (0.0004, 10.0003, 37.0),  # equator
    (60.1699, 24.9384, 200.0),  # Helsinki
    (-33.86, 151.21, -120.0),  # southern hemisphere
]


@pytest.fixture(scope="module")
def coord_server():
    with TileServer(coordinate_provider(), "png") as srv:
        yield srv


@pytest.mark.parametrize("lat,lon,heading_deg", POSES)
def test_crop_pixels_land_where_the_convention_says(coord_server, tmp_path, lat, lon, heading_deg):
    provider = open_tile_provider(coord_server.url_template, cache_root=tmp_path)
    grid = BEVGrid(0.2)
    cropper = SatelliteCropper(provider, zoom=20, grid=grid, interpolation=cv2.INTER_NEAREST)
    h = math.radians(heading_deg)
    assert len(cropper.tiles_for(lat, lon, h)) >= 9
    crop = cropper.crop(lat, lon, h)
    assert crop.shape == (500, 250, 3)
    rr, cc = np.meshgrid(np.arange(0, 500, 7), np.arange(0, 250, 7), indexing="ij")
    x, y = grid.pixel_to_ego(rr, cc)
    lon_e, lat_e = utm_ego_to_lonlat(x, y, lat, lon, h)
    gx_e, gy_e = lonlat_to_global_px(lon_e, lat_e, 20)
    gx, gy = decode_coordinates(crop[rr, cc], gx_e, gy_e)
    # The sampled source pixel must contain the expected location: |centre − expected| ≤ ½ source pixel
    # per axis. Allowing 0.1 source pixel more bounds the crop's geometric error by 0.1 · 0.15 m = 1.5 cm,
    # far inside half an output pixel (0.1 m).
    dev_x = np.abs(gx + 0.5 - gx_e).max()
    dev_y = np.abs(gy + 0.5 - gy_e).max()
    assert dev_x <= 0.6 and dev_y <= 0.6, (dev_x, dev_y)
    src_m = 2 * math.pi * 6378137 * math.cos(math.radians(lat)) / 2**28
    assert (max(dev_x, dev_y) - 0.5) * src_m < 0.5 * grid.res_m_per_px


def test_known_gps_points_land_in_their_pixel(coord_server, tmp_path):
    """A GPS point 30 m ahead and 10 m left of the ego appears in the output pixel the convention names."""
    lat, lon, heading_deg = POSES[0]
    h = math.radians(heading_deg)
    provider = open_tile_provider(coord_server.url_template, cache_root=tmp_path)
    grid = BEVGrid(0.2)
    crop = SatelliteCropper(provider, zoom=20, grid=grid, interpolation=cv2.INTER_NEAREST).crop(lat, lon, h)
    for x, y in [(30.0, 10.0), (-45.0, -20.0), (0.0, 0.0), (49.9, 24.9)]:
        plon, plat = utm_ego_to_lonlat(x, y, lat, lon, h)
        r, c = grid.ego_to_pixel(x, y)
        r, c = int(np.floor(r + 0.5)), int(np.floor(c + 0.5))
        gx_p, gy_p = lonlat_to_global_px(plon, plat, 20)
        gx, gy = decode_coordinates(crop[r : r + 1, c : c + 1], np.array([gx_p]), np.array([gy_p]))
        # the sampled source pixel is within half an output pixel (= 0.2 m / 0.119 m ≈ 0.84 source px) + its own half
        assert abs(gx[0] + 0.5 - gx_p) <= 0.84 + 0.5 and abs(gy[0] + 0.5 - gy_p) <= 0.84 + 0.5


def test_512px_tiles_and_other_resolution(tmp_path):
    with TileServer(coordinate_provider(512), "png") as srv:
        provider = open_tile_provider(srv.url_template, cache_root=tmp_path, tile_size_px=512)
        grid = BEVGrid(0.5)
        lat, lon, h = 30.2866527, -97.7448016, 1.2
        crop = SatelliteCropper(provider, zoom=19, grid=grid, interpolation=cv2.INTER_NEAREST).crop(lat, lon, h)
        assert crop.shape == (200, 100, 3)
        x, y = grid.pixel_to_ego(150, 20)
        lon_e, lat_e = utm_ego_to_lonlat(x, y, lat, lon, h)
        gx_e, gy_e = lonlat_to_global_px(lon_e, lat_e, 19, 512)
        gx, gy = decode_coordinates(crop[150:151, 20:21], np.array([gx_e]), np.array([gy_e]))
        assert abs(gx[0] + 0.5 - gx_e) <= 0.6 and abs(gy[0] + 0.5 - gy_e) <= 0.6
