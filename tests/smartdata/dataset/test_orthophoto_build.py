"""A dataset from a georeferenced image and a lane-graph GeoJSON: drive frames over the lanes, SD derived from
them (labelled simulated), crops cut from the image; frames whose crop leaves the image are skipped with the
reason, and a malformed world file stops the build with one line naming it."""

from __future__ import annotations

import cv2
import numpy as np

from smartdata.orthophoto import open_orthophoto
from smartdata.shards.reader import DatasetReader
from tests.conftest import smart
from tests.hdmap_fixtures.lane_geojson_fixture import ORIGIN, write_lane_graph
from tests.orthophoto_fixtures import utm_world, write_world_image

SIZE_PX = 640  # 0.5 m pixels: 320 m around the junction; the lanes reach 100 m out, so the ends' crops leave it


def _gradient_image(size: int) -> np.ndarray:
    """R grows eastwards, G southwards: smooth, so a JPEG'd crop still says where it was cut."""
    jj, ii = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    return np.stack([ii * 255 // (size - 1), jj * 255 // (size - 1), np.full_like(ii, 128)], axis=-1).astype(np.uint8)


def _pipeline(tmp_path, roots, image) -> str:
    path = tmp_path / "p.toml"
    path.write_text(f"""
[dataset]
name = "ortho"
cache_root = "{tmp_path / "cache"}"
[inputs]
roots = [{", ".join(f'"{r}"' for r in roots)}]
[sampling]
drive = {{spacing_m = 10, both_directions = true}}
[sd]
source = "derived"
[imagery]
source = "{image}"
[output]
inputs_per_task = 1
max_skipped_fraction = 0.9
""")
    return str(path)


def test_build_from_an_orthophoto_and_a_lane_graph(tmp_path):
    lanes = write_lane_graph(tmp_path / "crossroads.geojson")
    world = utm_world(ORIGIN[0] + 0.0004, ORIGIN[1], 0.5, SIZE_PX, SIZE_PX // 2)  # 45 m north of the junction
    image = write_world_image(tmp_path / "ortho.jpg", _gradient_image(SIZE_PX)[: SIZE_PX // 2], world)
    ds = tmp_path / "ds"
    r = smart("dataset", "build", _pipeline(tmp_path, [lanes], image), "--out", ds, "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    manifest = DatasetReader(ds).manifest
    assert manifest["counts"]["frames"] > 5 and manifest["counts"]["frames_skipped"] > 5
    reasons = {s["reason"] for s in manifest["skipped"] if s["frame_id"]}
    assert all(x.startswith("imagery: ") and "orthophoto:ortho.jpg" in x for x in reasons), reasons
    assert any("reaches past the edge" in x for x in reasons)
    georef = open_orthophoto(image).images[0].georef
    for row in DatasetReader(ds).iter_rows(columns=None):
        assert row["sat_source"] == "orthophoto:ortho.jpg" and row["simulated"]  # the SD roads are derived
        assert row["map_source"].startswith("geojson:sha256:") and row["lane_points"]
        crop = cv2.cvtColor(cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        X, Y = georef.lonlat_to_px(np.array([row["lon_deg"]]), np.array([row["lat_deg"]]))
        expected = np.array([X[0] * 255 / (SIZE_PX - 1), Y[0] * 255 / (SIZE_PX - 1)])
        centre = crop[248:252, 123:127].reshape(-1, 3).mean(axis=0)[:2]
        assert np.abs(centre - expected).max() < 3.0, (row["frame_id"], centre, expected)


def test_a_malformed_world_file_stops_the_build_with_one_line(tmp_path):
    lanes = write_lane_graph(tmp_path / "crossroads.geojson")
    world = utm_world(ORIGIN[0], ORIGIN[1], 0.5, 64, 64)
    image = write_world_image(tmp_path / "ortho.png", _gradient_image(64), world, prj="GEOGCS[nonsense")
    r = smart("dataset", "build", _pipeline(tmp_path, [lanes], image), "--out", tmp_path / "ds", "--no-preview")
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(tmp_path / "ortho.prj") in lines[0] and "not a CRS pyproj knows" in lines[0], lines
