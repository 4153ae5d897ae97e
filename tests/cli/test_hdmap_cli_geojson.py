"""``smart hdmap info | lanegraph | show`` on a lane-graph GeoJSON, as on the other formats; a malformed file is
one line naming it (exit 2)."""

from __future__ import annotations

import json

import cv2

from tests.conftest import smart
from tests.hdmap_fixtures.lane_geojson_fixture import ORIGIN, lane_graph_doc, write_lane_graph


def test_info_lanegraph_and_show(tmp_path):
    path = write_lane_graph(tmp_path / "crossroads.geojson")
    r = smart("hdmap", "info", path, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert (info["format"], info["lanes"], info["successors"]) == ("geojson", 7, 6)
    west, south, east, north = info["bbox_lonlat"]
    assert west < ORIGIN[1] < east and south < ORIGIN[0] < north
    r = smart(
        "hdmap", "lanegraph", path, "--lat", ORIGIN[0] - 0.0003, "--lon", ORIGIN[1], "--heading-enu-deg", 90, "--json"
    )
    assert r.returncode == 0, r.stderr
    graph = json.loads(r.stdout)
    assert len(graph["lane_centerline"]) >= 4 and sum(map(sum, graph["topology_lclc"])) >= 3
    r = smart("hdmap", "show", path, "--out", tmp_path / "map.png", "--size-px", 400)
    assert r.returncode == 0, r.stderr
    assert cv2.imread(str(tmp_path / "map.png")).shape[:2] == (400, 400)


def test_a_malformed_file_is_one_line(tmp_path):
    doc = lane_graph_doc()
    doc["features"][0]["properties"]["successors"] = ["nowhere"]
    path = write_lane_graph(tmp_path / "dangling.geojson", doc)
    r = smart("hdmap", "info", path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(path) in lines[0] and "names successor 'nowhere'" in lines[0], r.stderr
