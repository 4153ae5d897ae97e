"""Crops cut from georeferenced images are exact: images whose pixels encode their own coordinates.

As for the tile sources (``tests/smartdata/tiles/test_sat_georegistration.py``): every sampled output pixel
(nearest neighbour) is decoded back to the image pixel it took, and compared with where the BEV convention puts
that output pixel, computed independently (ego → UTM grid with the convergence → WGS84 → the image's own
world-file numbers, inverted by hand). The sampled pixel must hold the expected point (|centre − expected| ≤
½ px, plus 0.1 px): with 0.1 m image pixels the crop is georegistered within 0.06 m, at several latitudes and
headings, from world files in EPSG:4326 and UTM (rotated too) and from GeoTIFFs; a mosaic of two neighbouring
images composes one crop across their seam; a frame outside the images is refused with its reason.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from smartdata.orthophoto import open_orthophoto
from smartdata.orthophoto.image_pixels import ImagePixels
from smartdata.raster.bev_grid import BEVGrid
from smartdata.raster.ego_geodesy import lonlat_to_ego
from smartdata.raster.orthophoto_crop import OrthophotoCropper, OutsideImagery
from tests.conftest import IMAGERY
from tests.orthophoto_fixtures import coordinate_image, utm_world, wgs84_world, write_geotiff, write_world_image
from tests.sat_fixtures import decode_coordinates
from tests.smartdata.tiles.test_sat_georegistration import utm_ego_to_lonlat

RES_M = 0.1  # image pixels
SIZE_PX = 1200  # 120 m: the crop's footprint (a 112 m circle) fits with any heading
GRID = BEVGrid(0.2)


def _check_registration(cropper: OrthophotoCropper, world, lat: float, lon: float, heading_deg: float, x0=0, y0=0):
    """Largest |sampled pixel centre − expected position| in image pixels, over a lattice of output pixels."""
    h = math.radians(heading_deg)
    crop = cropper.crop(lat, lon, h)
    assert crop.shape == (500, 250, 3)
    rr, cc = np.meshgrid(np.arange(0, 500, 7), np.arange(0, 250, 7), indexing="ij")
    x, y = GRID.pixel_to_ego(rr, cc)
    lon_e, lat_e = utm_ego_to_lonlat(x, y, lat, lon, h)
    X_e, Y_e = world.lonlat_to_px(np.asarray(lon_e), np.asarray(lat_e))
    X, Y = decode_coordinates(crop[rr, cc], X_e + x0, Y_e + y0)
    dev = max(np.abs(X - x0 + 0.5 - X_e).max(), np.abs(Y - y0 + 0.5 - Y_e).max())
    return dev, X - x0


@pytest.mark.parametrize(
    "crs,lat,lon,heading_deg",
    [
        ("wgs84", 25.8094, -80.1962, 37.0),  # Miami
        ("wgs84", 60.1699, 24.9384, -120.0),  # Helsinki: 2 × more degrees of longitude per metre
        ("wgs84", -33.86, 151.21, 200.0),  # southern hemisphere
        ("utm", 40.4435, -79.9956, 18.5),  # Pittsburgh, UTM 17N
        ("utm_rotated", 30.2867, -97.7448, 85.4),  # Austin, UTM 14N, image columns rotated by 20°
        ("utm", -33.86, 151.21, -60.0),  # UTM 56S
    ],
)
def test_world_file_crops_are_georegistered(tmp_path, crs, lat, lon, heading_deg):
    if crs == "wgs84":
        world = wgs84_world(lat, lon, RES_M, SIZE_PX, SIZE_PX)
    else:
        world = utm_world(lat, lon, RES_M, SIZE_PX, SIZE_PX, rotation_deg=20.0 if crs == "utm_rotated" else 0.0)
    path = write_world_image(tmp_path / "ortho.png", coordinate_image(SIZE_PX, SIZE_PX), world)
    cropper = OrthophotoCropper(open_orthophoto(path), GRID, interpolation=cv2.INTER_NEAREST)
    dev, _ = _check_registration(cropper, world, lat, lon, heading_deg)
    assert dev <= 0.6, dev  # the sampled pixel holds the point: ≤ (0.5 + 0.1) px = 0.06 m off
    assert (dev - 0.5) * RES_M < 0.1


@pytest.mark.parametrize("crs", ["wgs84", "utm"])
@pytest.mark.parametrize("pixel_is_point,compress", [(False, False), (True, True)])
def test_geotiff_crops_are_georegistered(tmp_path, crs, pixel_is_point, compress):
    lat, lon, heading_deg = 36.14, -115.23, 131.0
    world = (wgs84_world if crs == "wgs84" else utm_world)(lat, lon, RES_M, SIZE_PX, SIZE_PX)
    path = write_geotiff(tmp_path / "ortho.tif", coordinate_image(SIZE_PX, SIZE_PX), world, pixel_is_point, compress)
    mosaic = open_orthophoto(path)
    assert mosaic.images[0].georef.crs_name() == ("EPSG:4326" if crs == "wgs84" else "EPSG:32611")
    assert (ImagePixels(path).memory_mapped) == (not compress)  # uncompressed: windows read from a memory map
    cropper = OrthophotoCropper(mosaic, GRID, interpolation=cv2.INTER_NEAREST)
    dev, _ = _check_registration(cropper, world, lat, lon, heading_deg)
    assert dev <= 0.6, dev


def test_mosaic_of_two_neighbours_composes_one_crop_across_the_seam(tmp_path):
    lat, lon, heading_deg = 47.6062, -122.3321, 30.0  # Seattle
    world = wgs84_world(lat, lon, RES_M, SIZE_PX, SIZE_PX)
    full = coordinate_image(SIZE_PX, SIZE_PX)
    half = SIZE_PX // 2
    (tmp_path / "mosaic").mkdir()
    west = world
    east = type(world)(world.A, world.D, world.B, world.E, world.C + half * world.A, world.F, world.crs)
    write_world_image(tmp_path / "mosaic" / "a_west.png", full[:, :half], west)
    write_world_image(tmp_path / "mosaic" / "b_east.png", full[:, half:], east)
    (tmp_path / "mosaic" / "notes.png").write_bytes((tmp_path / "mosaic" / "a_west.png").read_bytes())  # no world file
    mosaic = open_orthophoto(tmp_path / "mosaic")
    assert [im.path.name for im in mosaic.images] == ["a_west.png", "b_east.png"]
    assert mosaic.unplaced == ("notes.png",) and mosaic.label == "orthophoto:mosaic/ (2 images)"
    cropper = OrthophotoCropper(mosaic, GRID, interpolation=cv2.INTER_NEAREST)
    assert len(cropper.images_for(lat, lon, math.radians(heading_deg))) == 2
    dev, X = _check_registration(cropper, world, lat, lon, heading_deg)
    assert dev <= 0.6, dev
    assert (X < half).sum() > 100 and (X >= half).sum() > 100  # both images gave pixels


def test_frames_outside_the_images_are_refused_with_the_reason(tmp_path):
    lat, lon = 25.8094, -80.1962
    path = write_world_image(
        tmp_path / "ortho.png", coordinate_image(SIZE_PX, SIZE_PX), wgs84_world(lat, lon, RES_M, SIZE_PX, SIZE_PX)
    )
    cropper = OrthophotoCropper(open_orthophoto(path), GRID)
    with pytest.raises(OutsideImagery, match=r"lies outside every image of orthophoto:ortho\.png"):
        cropper.crop(lat + 0.01, lon, 0.0)  # 1.1 km north
    with pytest.raises(OutsideImagery, match=r"reaches past the edge of orthophoto:ortho\.png \(\d+\.\d % of it"):
        cropper.crop(lat + 50.0 / 110_574.0, lon, 0.0)  # 50 m north: the crop's front half is off the image


def test_real_geotiff_labelled_roads_lie_on_road_pixels():
    """The shipped SpaceNet Las Vegas GeoTIFF (16-bit, EPSG:4326 geokeys) and its road mask, cropped directly."""
    lat, lon, h = 36.14038, -115.23172, math.radians(10.0)
    img = OrthophotoCropper(open_orthophoto(IMAGERY / "spacenet_vegas_pan_0p3m.tif"), GRID).crop(lat, lon, h)
    mask_src = open_orthophoto(IMAGERY / "spacenet_vegas_road_mask_4m.tif")
    mask = OrthophotoCropper(mask_src, GRID, interpolation=cv2.INTER_NEAREST).crop(lat, lon, h)
    assert img.std() > 10  # real texture, scaled from 11-bit values
    roads = json.loads((IMAGERY / "spacenet_vegas_roads.geojson").read_text())
    fractions = []
    for offset_m in (0.0, 4.0):
        hits = total = 0
        for f in roads["features"]:
            line = np.array(f["geometry"]["coordinates"])[:, :2]
            dense = np.concatenate([np.linspace(a, b, 200, endpoint=False) for a, b in zip(line[:-1], line[1:])])
            x, y = lonlat_to_ego(dense[:, 0], dense[:, 1], lat, lon, h)
            r, c = GRID.ego_to_pixel(x, y + offset_m)
            r, c = np.floor(r + 0.5).astype(int), np.floor(c + 0.5).astype(int)
            inside = (r >= 0) & (r < GRID.height_px) & (c >= 0) & (c < GRID.width_px)
            hits += int((mask[r[inside], c[inside], 0] > 127).sum())
            total += int(inside.sum())
        assert total > 200
        fractions.append(hits / total)
    assert fractions[0] >= 0.95 and fractions[1] < 0.6, fractions
