"""``smart sat crop --source IMAGE``: crops cut from a georeferenced image; frames outside it skipped with a
line; a malformed world file is one line naming the file (exit 2)."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np

from smartdata.orthophoto import open_orthophoto
from tests.conftest import smart
from tests.orthophoto_fixtures import coordinate_image, wgs84_world, write_world_image
from tests.sat_fixtures import decode_coordinates

LAT, LON = 25.8094, -80.1962


def _frame(frame_id: str, lat: float, lon: float, heading_enu_rad: float) -> dict:
    return {
        "frame_id": frame_id,
        "scenario_id": "s",
        "city": "MIA",
        "timestep": 0,
        "timestamp_ns": 0,
        "city_x_m": 0.0,
        "city_y_m": 0.0,
        "city_z_m": 0.0,
        "city_heading_rad": heading_enu_rad,
        "lat_deg": lat,
        "lon_deg": lon,
        "heading_enu_rad": heading_enu_rad,
    }


def _crop_at_the_centre(image, out):
    return smart("sat", "crop", "--source", image, "--lat", LAT, "--lon", LON, "--heading-enu-deg", 0, "--out", out)


def test_crop_one_pose_and_a_frames_file(tmp_path):
    world = wgs84_world(LAT, LON, 0.2, 700, 700)
    image = write_world_image(tmp_path / "ortho.png", coordinate_image(700, 700), world)
    r = _crop_at_the_centre(image, tmp_path / "c.png")
    assert r.returncode == 0, r.stderr
    crop = cv2.cvtColor(cv2.imread(str(tmp_path / "c.png")), cv2.COLOR_BGR2RGB)
    assert crop.shape == (500, 250, 3)
    X, Y = open_orthophoto(image).images[0].georef.lonlat_to_px(np.array([LON]), np.array([LAT]))
    gx, gy = decode_coordinates(crop[249:251, 124:126].reshape(-1, 3), X, Y)  # the four pixels round the ego
    assert np.abs(gx + 0.5 - X).max() <= 1.5 and np.abs(gy + 0.5 - Y).max() <= 1.5  # 0.2 m pixels, bilinear
    frames = [_frame("inside", LAT, LON, math.pi / 3), _frame("outside", LAT + 0.01, LON, 0.0)]
    (tmp_path / "frames.json").write_text(json.dumps(frames))
    r = smart("sat", "crop", "--source", image, "--frames", tmp_path / "frames.json", "--out", tmp_path / "crops")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "crops").iterdir()) == ["inside.png"]
    assert "outside: skipped (frame at lat" in r.stderr and "1 crops written" in r.stderr


def test_a_malformed_world_file_is_one_line(tmp_path):
    image = write_world_image(tmp_path / "ortho.png", coordinate_image(64, 64), wgs84_world(LAT, LON, 0.5, 64, 64))
    (tmp_path / "ortho.pgw").write_text("0.5\n0\n0\n")
    r = _crop_at_the_centre(image, tmp_path / "c.png")
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(tmp_path / "ortho.pgw") in lines[0] and "holds 6 numbers" in lines[0], r.stderr
