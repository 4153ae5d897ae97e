"""Opening orthophoto sources: sidecar names, folders, and malformed world files, ``.prj`` files and GeoTIFFs,
each refused with one line naming the file and what to change."""

from __future__ import annotations

import pytest

from smartdata.errors import ConfigError, InputFileError
from smartdata.orthophoto import is_orthophoto_source, open_orthophoto
from smartdata.orthophoto.world_file import find_world_file
from smartdata.tiles.provider import open_tile_provider, tile_layout
from tests.orthophoto_fixtures import coordinate_image, utm_world, wgs84_world, write_geotiff, write_world_image

LAT, LON = 25.8094, -80.1962


def _image(tmp_path, name="ortho.png", size=64):
    return write_world_image(tmp_path / name, coordinate_image(size, size), wgs84_world(LAT, LON, 0.5, size, size))


def test_sidecars_by_their_usual_names(tmp_path):
    jpg = write_world_image(tmp_path / "a.jpg", coordinate_image(32, 32), wgs84_world(LAT, LON, 0.5, 32, 32))
    assert find_world_file(jpg) == tmp_path / "a.jgw"
    (tmp_path / "a.jgw").rename(tmp_path / "a.wld")
    assert find_world_file(jpg) == tmp_path / "a.wld"
    (tmp_path / "a.wld").rename(tmp_path / "a.JGW")
    assert find_world_file(jpg) == tmp_path / "a.JGW"
    image = open_orthophoto(jpg).images[0]
    assert (image.width_px, image.height_px) == (32, 32)  # from the JPEG header
    w, s, e, n = image.bbox_lonlat
    assert w < LON < e and s < LAT < n


def test_what_counts_as_an_orthophoto_source(tmp_path):
    png = _image(tmp_path)
    tiles = tmp_path / "tiles" / "20" / "1"
    tiles.mkdir(parents=True)
    (tiles / "2.png").write_bytes(png.read_bytes())
    assert is_orthophoto_source(str(png)) and is_orthophoto_source(str(tmp_path))
    assert not is_orthophoto_source(str(tmp_path / "tiles"))  # a <z>/<x>/<y> tile folder
    assert not is_orthophoto_source("https://tiles.example/{z}/{x}/{y}.png") and not is_orthophoto_source("mapbox")
    layout = tile_layout(str(png))
    assert (layout.tile_size_px, layout.network, layout.name) == (0, False, "orthophoto-ortho.png")
    with pytest.raises(ConfigError, match="not a tile source: crops are cut from it directly"):
        open_tile_provider(str(png))


def test_mixed_crs_folder(tmp_path):
    _image(tmp_path, "a.png")
    write_world_image(tmp_path / "b.png", coordinate_image(40, 40), utm_world(LAT, LON + 0.001, 0.5, 40, 40))
    write_geotiff(tmp_path / "c.tif", coordinate_image(40, 40), utm_world(LAT + 0.001, LON, 0.5, 40, 40))
    mosaic = open_orthophoto(tmp_path)
    assert [im.georef.crs_name() for im in mosaic.images] == ["EPSG:4326", "EPSG:32617", "EPSG:32617"]


MALFORMED = [  # (what to break, the file the message must name, the problem it must state)
    ("five_lines", "ortho.pgw", "holds 6 numbers, one a line (A, D, B, E, C, F); this one has 5 lines"),
    ("not_a_number", "ortho.pgw", "'0.5x' is not a number"),
    ("zero_pixel", "ortho.pgw", "degenerate"),
    ("bad_prj", "ortho.prj", "not a CRS pyproj knows"),
    ("empty_prj", "ortho.prj", "the .prj file is empty"),
    ("no_prj", "ortho.pgw", "a world file without a CRS: add ortho.prj beside it"),
    ("no_world_file", "ortho.png", "the image has no georeference: add a world file (ortho.pgw, ortho.prj)"),
    ("not_an_image", "ortho.png", "not a PNG, JPEG or TIFF image"),
]


@pytest.mark.parametrize("case,file,problem", MALFORMED)
def test_malformed_sidecars_are_one_line_naming_the_file(tmp_path, case, file, problem):
    png = _image(tmp_path)
    wld, prj = tmp_path / "ortho.pgw", tmp_path / "ortho.prj"
    numbers = wld.read_text().splitlines()
    if case == "five_lines":
        wld.write_text("\n".join(numbers[:5]))
    elif case == "not_a_number":
        wld.write_text("\n".join(["0.5x", *numbers[1:]]))
    elif case == "zero_pixel":
        wld.write_text("\n".join(["0", "0", "0", *numbers[3:]]))
    elif case == "bad_prj":
        prj.write_text('GEOGCS["nowhere",DATUM["x"]]')
    elif case == "empty_prj":
        prj.write_text("  \n")
    elif case == "no_prj":
        prj.unlink()
    elif case == "no_world_file":
        wld.unlink()
    elif case == "not_an_image":
        png.write_text("<html>not an image</html>")
    with pytest.raises(InputFileError) as info:
        open_orthophoto(png)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(tmp_path / file) + ": ") and problem in msg, msg


def test_geotiff_without_an_epsg_code_asks_for_a_prj(tmp_path):
    world = wgs84_world(LAT, LON, 0.5, 32, 32)
    tif = write_geotiff(tmp_path / "user.tif", coordinate_image(32, 32), world)
    import tifffile

    tifffile.imwrite(  # the same tags, the CRS user-defined (32767)
        tif,
        coordinate_image(32, 32),
        photometric="rgb",
        extratags=[
            (33550, "d", 3, (world.A, -world.E, 0.0)),
            (33922, "d", 6, (0.0, 0.0, 0.0, world.C, world.F, 0.0)),
            (34735, "H", 8, (1, 1, 0, 1, 2048, 0, 1, 32767)),
        ],
    )
    with pytest.raises(InputFileError, match=r"user\.tif: the GeoTIFF's geokeys name no EPSG code .* add user\.prj"):
        open_orthophoto(tif)
    (tmp_path / "user.prj").write_text("EPSG:4326")
    assert open_orthophoto(tif).images[0].georef.crs_name() == "EPSG:4326"
    plain = tmp_path / "plain.tif"
    tifffile.imwrite(plain, coordinate_image(16, 16), photometric="rgb")
    with pytest.raises(InputFileError, match=r"plain\.tif: the image has no georeference"):
        open_orthophoto(plain)


def test_folder_without_placed_images_and_missing_source(tmp_path):
    (tmp_path / "placed").mkdir()
    (tmp_path / "photos").mkdir()
    (tmp_path / "photos" / "photo.png").write_bytes(_image(tmp_path / "placed").read_bytes())
    with pytest.raises(InputFileError, match="no georeferenced image in this folder"):
        open_orthophoto(tmp_path / "photos")
    with pytest.raises(InputFileError, match="orthophoto not found"):
        open_orthophoto(tmp_path / "missing.jpg")
