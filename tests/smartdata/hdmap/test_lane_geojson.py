"""Lane-graph GeoJSON as an HD map: lanes, successors and intersection flags read back exactly; drive frames and
lane graphs as for the other formats; malformed files refused with one line naming the file and the problem."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from smartdata.av2.lane_graph import lane_graph_for_frame
from smartdata.dataset.inputs import HDMapInput, discover_build_inputs
from smartdata.hdmap.detect import detect_format, read_hd_map, try_read_hd_map
from smartdata.hdmap.drive_frames import DriveSamplingConfig, frame_at_pose, sample_drive_frames
from smartdata.hdmap.errors import HDMapError
from tests.hdmap_fixtures.lane_geojson_fixture import ORIGIN, lane_graph_doc, write_lane_graph


def test_lanes_successors_and_flags_read_back_exactly(tmp_path):
    path = write_lane_graph(tmp_path / "crossroads.geojson")
    lane_map = read_hd_map(path)
    assert lane_map.format == "geojson" and detect_format(path, path.read_bytes()) == "geojson"
    native = lane_map.native_ids
    by_native = {v: k for k, v in native.items()}
    doc = lane_graph_doc()
    assert sorted(native.values()) == sorted(str(f["properties"]["id"]) for f in doc["features"])
    for f in doc["features"]:
        props = f["properties"]
        seg = lane_map.hd_map.lane_segments[by_native[str(props["id"])]]
        assert seg.lane_type == "VEHICLE"
        assert seg.is_intersection == (props["kind"] == "link")
        assert sorted(native[s] for s in seg.successors) == sorted(str(s) for s in props["successors"])
        centre = seg.centerline()
        lat, lon = lane_map.georef.local_to_wgs84(centre[:, 0], centre[:, 1])
        expected = np.array(f["geometry"]["coordinates"])
        assert centre.shape == (len(expected), 3)
        assert np.abs(lon - expected[:, 0]).max() < 1e-10 and np.abs(lat - expected[:, 1]).max() < 1e-10
    s = lane_map.summary()
    assert (s.lanes, s.successors) == (7, 6)
    assert s.lane_km == pytest.approx((90 * 4 + 20 * 2 + math.pi * 5) / 1000, rel=1e-3)
    assert lane_map.dropped_links == 0 and any("centrelines only" in n for n in lane_map.notes)


def test_without_kind_the_intersection_flag_is_derived_from_crossings(tmp_path):
    lane_map = read_hd_map(write_lane_graph(tmp_path / "nokind.geojson", lane_graph_doc(with_kind=False)))
    flagged = {lane_map.native_ids[k] for k, ls in lane_map.hd_map.lane_segments.items() if ls.is_intersection}
    assert flagged == {"2", "7"}


def test_drive_frames_and_lane_graphs_work_as_for_other_formats(tmp_path):
    path = write_lane_graph(tmp_path / "crossroads.geojson")
    lane_map = read_hd_map(path)
    frames = sample_drive_frames(lane_map, DriveSamplingConfig(spacing_m=10))
    assert len(frames) > 20 and all(f.city == "HDMAP" and f.frame_id.startswith(lane_map.sha8) for f in frames)
    north = next(f for f in frames if f.frame_id.startswith(f"{lane_map.sha8}_1_"))
    assert math.degrees(north.heading_enu_rad) == pytest.approx(90.0, abs=0.1)  # lane 1 runs north
    frame = frame_at_pose(lane_map, ORIGIN[0] - 30 / 111_000, ORIGIN[1], math.pi / 2)
    graph = lane_graph_for_frame(lane_map.hd_map, frame.city_SE3_ego(), frame.frame_id)
    assert len(graph.lanes) >= 4 and graph.topology_lclc.sum() >= 3
    assert [type(i) for i in discover_build_inputs(tmp_path)] == [HDMapInput]  # found in a folder by its suffix


def _mutated(mutate) -> dict:
    doc = copy.deepcopy(lane_graph_doc())
    mutate(doc)
    return doc


def _set(doc: dict, k: int, key: str, value) -> None:
    doc["features"][k]["properties"][key] = value


MALFORMED = [
    ("bad_json", None, "malformed JSON"),
    ("not_a_collection", lambda d: d.update(type="Feature"), "a JSON file that is not a GeoJSON FeatureCollection"),
    ("no_features", lambda d: d.update(features=[]), "holds no features"),
    (
        "point",
        lambda d: d["features"][2].update(geometry={"type": "Point", "coordinates": [0, 0]}),
        "feature 2 (id 3) is a Point, not a LineString",
    ),
    ("no_geometry", lambda d: d["features"][1].update(geometry=None), "feature 1 (id 2) has no geometry"),
    (
        "no_coordinates",
        lambda d: d["features"][0]["geometry"].pop("coordinates"),
        "feature 0 (id 1): its LineString has no coordinates",
    ),
    (
        "one_position",
        lambda d: d["features"][0]["geometry"].update(coordinates=[[-122.3, 47.6], [-122.3, 47.6]]),
        "fewer than two distinct positions",
    ),
    (
        "lat_lon_swapped",
        lambda d: d["features"][0]["geometry"].update(coordinates=[[47.6, -122.3], [47.6, -122.31]]),
        "is not [lon, lat] in degrees",
    ),
    ("dangling_successor", lambda d: _set(d, 3, "successors", [99]), "lane '4' names successor '99', which is no lane"),
    ("successors_not_list", lambda d: _set(d, 3, "successors", 5), "properties.successors must be a list"),
    ("no_successors", lambda d: d["features"][3]["properties"].pop("successors"), "properties.successors must be"),
    ("no_id", lambda d: d["features"][5]["properties"].pop("id"), "feature 5 has no properties.id"),
    ("duplicate_id", lambda d: _set(d, 6, "id", 1), "feature 6 (id 1): the id is used by another lane"),
    ("unknown_kind", lambda d: _set(d, 0, "kind", "ramp"), "properties.kind 'ramp' is neither 'link' nor 'way'"),
]


@pytest.mark.parametrize("case,mutate,problem", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_files_are_refused_with_one_line(tmp_path, case, mutate, problem):
    path = tmp_path / f"{case}.geojson"
    if mutate is None:
        path.write_text('{"type": "FeatureCollection", "features": [')
    else:
        write_lane_graph(path, _mutated(mutate))
    with pytest.raises(HDMapError) as info:
        read_hd_map(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and problem in msg and "\n" not in msg, msg
    lane_map, reason = try_read_hd_map(path)  # the build's entry point: skipped with the same line
    assert lane_map is None and reason == msg


def test_other_json_is_not_a_lane_graph(tmp_path):
    path = tmp_path / "log_map_archive_x.json"
    path.write_text('{"lane_segments": {}, "drivable_areas": {}}')
    with pytest.raises(HDMapError, match="a JSON file that is not a GeoJSON FeatureCollection of lanes"):
        read_hd_map(path)
