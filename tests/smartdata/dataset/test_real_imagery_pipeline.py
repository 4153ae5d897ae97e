"""The shipped pipeline for real imagery (``pipelines/real_imagery.toml``) builds a dataset from the layout its
comments describe: lane graphs under data/real_imagery/lanes/, a folder mosaic of georeferenced images under
data/real_imagery/images/ (generated here: two images, north and south of a junction); without the data it stops
with one line naming the folder to fill."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np

from smartdata.shards.reader import DatasetReader
from tests.conftest import smart
from tests.hdmap_fixtures.lane_geojson_fixture import ORIGIN, write_lane_graph
from tests.orthophoto_fixtures import utm_world, write_world_image

PIPELINE = Path(__file__).resolve().parents[3] / "pipelines" / "real_imagery.toml"
SIZE_PX = 640  # 0.5 m pixels, 320 m × 160 m per image


def _project(tmp_path: Path) -> Path:
    (tmp_path / "pipelines").mkdir()
    shutil.copy(PIPELINE, tmp_path / "pipelines" / PIPELINE.name)
    return tmp_path / "pipelines" / PIPELINE.name


def test_the_real_imagery_pipeline_builds_from_its_documented_layout(tmp_path):
    pipe = _project(tmp_path)
    data = tmp_path / "data" / "real_imagery"
    (data / "lanes").mkdir(parents=True)
    (data / "images").mkdir()
    write_lane_graph(data / "lanes" / "crossroads.geojson")
    for name, dlat, grey in (("north", 0.0004, 60), ("south", -0.0004, 160)):  # each image its own grey
        world = utm_world(ORIGIN[0] + dlat, ORIGIN[1], 0.5, SIZE_PX, SIZE_PX // 2)
        write_world_image(data / "images" / f"{name}.jpg", np.full((SIZE_PX // 2, SIZE_PX, 3), grey, np.uint8), world)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    rows = list(
        DatasetReader(tmp_path / "ds").iter_rows(columns=["sat_source", "simulated", "lane_points", "sat_jpeg"])
    )
    assert len(rows) > 5 and all(row["lane_points"] and row["simulated"] for row in rows)  # SD derived: simulated
    assert {row["sat_source"] for row in rows} == {"orthophoto:images/ (2 images)"}
    greys = {round(cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_GRAYSCALE).mean()) for row in rows}
    # crops cut from one image, and crops near the seam composed of both (each pixel from the image that holds it)
    assert 60 in greys and any(70 < g < 150 for g in greys), str(sorted(greys))


def test_without_its_data_the_pipeline_names_the_folder_to_fill(tmp_path):
    pipe = _project(tmp_path)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--no-preview")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert str(tmp_path / "data" / "real_imagery" / "lanes") in lines[0] and "real_imagery.toml" in lines[0], lines
