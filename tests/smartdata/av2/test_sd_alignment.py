"""The whole chain city frame → WGS84 → OSM → ego frame, on the eight real SD++ scenarios.

For every scenario, the median distance from ground-truth lane points to the nearest SD polyline, both in
the ego frame, lies between 0.5 m and 6 m (lanes sit beside their road's OSM centreline). A heading or
geo-referencing error of a few degrees or metres would push it out of range or make it inconsistent.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
import shapely

from smartdata.av2.frames import SamplingConfig, sample_frames
from smartdata.av2.hd_map import HDMap
from smartdata.av2.inputs import discover_inputs
from smartdata.av2.lane_graph import lane_graph_for_frame
from smartdata.sd.osm_file import read_osm_file
from smartdata.sd.regional_index import RegionalSDIndex
from tests.conftest import sdpp_scenarios


def _median_distance(item, heading_error_rad=0.0):
    index = RegionalSDIndex(read_osm_file(next(item.folder.glob("*_r_200.osm"))))
    hd_map = HDMap.from_json_file(item.map_path)
    dists = []
    for f in sample_frames(item, SamplingConfig(0.5), hd_map):
        graph = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id)
        crop = index.crop(f.lat_deg, f.lon_deg, f.heading_enu_rad + heading_error_rad, f.frame_id, margin_m=20)
        lines = shapely.MultiLineString([p.points_xy for p in crop.polylines])
        pts = np.concatenate([lane.points[:, :2] for lane in graph.lanes])  # the 11-point lanes of the lane graph
        dists.append(shapely.distance(shapely.points(pts), lines))
    return float(np.median(np.concatenate(dists)))


@pytest.mark.parametrize("folder", sdpp_scenarios(), ids=lambda p: p.name[:8])
def test_gt_lanes_lie_beside_osm_roads(folder):
    item = discover_inputs(folder)[0]
    median = _median_distance(item)
    assert 0.5 <= median <= 6.0, median


def test_a_wrong_heading_is_detected():
    item = discover_inputs(sdpp_scenarios()[2])[0]
    assert _median_distance(item) < 0.6 * _median_distance(item, heading_error_rad=np.radians(10))


def test_cli_crop_from_frames_file(tmp_path):
    folder = sdpp_scenarios()[0]
    frames = subprocess.run(
        [sys.executable, "-m", "smartmodel.cli", "av2", "frames", folder, "--json", "--rate-hz", "0.5"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    (tmp_path / "frames.json").write_text(frames)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "smartmodel.cli",
            "sd",
            "crop",
            next(folder.glob("*.osm")),
            "--frames",
            tmp_path / "frames.json",
            "--json",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    crops = json.loads(r.stdout)
    assert [c["frame_id"] for c in crops] == [f["frame_id"] for f in json.loads(frames)]
    assert all(c["polylines"] for c in crops)
