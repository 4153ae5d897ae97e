"""Lanelet2 reader on the two real maps, format detection, and one clear error per malformed map."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from smartdata.hdmap.detect import detect_format, read_hd_map, try_read_hd_map
from smartdata.hdmap.errors import HDMapError
from smartdata.hdmap.lanelet2 import read_lanelet2
from tests.conftest import SAMPLES

HDMAPS = SAMPLES / "hdmaps"
KARLSRUHE = HDMAPS / "lanelet2" / "karlsruhe_lanelet2_example" / "mapping_example.osm"
KASHIWA = HDMAPS / "lanelet2" / "kashiwanoha_tier4" / "lanelet2_map.osm"


@lru_cache(maxsize=None)
def _map(path):
    return read_hd_map(path)


@pytest.mark.parametrize(
    "path, lanes, km, succ, bbox",
    [
        # measured once with the lanelet2 1.2.3 routing graph (German vehicle rules): the same lanes (388 incl.
        # 60 reversed copies of one_way=no lanelets) and successor relations (378 in all, 317 from non-inverted)
        (KARLSRUHE, 388, 5.1676, 378, (8.4128414, 49.0017861, 8.4587619, 49.011149)),
        (KASHIWA, 77, 1.6545, 93, (139.9326599, 35.9026431, 139.9344707, 35.9039294)),
    ],
)
def test_real_lanelet2_summary(path, lanes, km, succ, bbox):
    s = _map(path).summary()
    assert (s.format, s.lanes, s.successors) == ("lanelet2", lanes, succ)
    assert s.lane_km == pytest.approx(km, abs=1e-3)
    assert np.allclose(s.bbox_lonlat, bbox, atol=2e-7)
    assert s.crs.startswith("+proj=tmerc")


def test_karlsruhe_lanelets_as_lanelet2_counts_them():
    lanes = _map(KARLSRUHE).vehicle_lanes()
    forward = {k: ls for k, ls in lanes.items() if k > 0}
    assert len(forward) == 328  # lanelet2: 345 road/highway lanelets, 17 of them closed to vehicles (participant:*)
    assert sum(1 for k, ls in forward.items() for s in ls.successors if s in lanes) == 317
    assert all(-k in lanes for k in lanes if k < 0)


def test_karlsruhe_successors_are_the_shared_end_node_relation():
    """Brute force over all pairs: b follows a iff b's bounds start exactly where a's bounds end."""
    lanes = _map(KARLSRUHE).hd_map.lane_segments
    ends = {k: (ls.left_boundary[-1], ls.right_boundary[-1]) for k, ls in lanes.items()}
    starts = {k: (ls.left_boundary[0], ls.right_boundary[0]) for k, ls in lanes.items()}
    expected = {
        (a, b)
        for a in lanes
        for b in lanes
        if b != -a and np.array_equal(ends[a][0], starts[b][0]) and np.array_equal(ends[a][1], starts[b][1])
    }
    got = {(a, s) for a, ls in lanes.items() for s in ls.successors}
    assert got == expected and len(got) > 300
    assert all(a in lanes[b].predecessors for a, b in got)


def test_lanelet_left_bound_lies_left_of_the_right_bound():
    for ls in _map(KARLSRUHE).vehicle_lanes().values():
        c = ls.centerline()
        d = c[-1, :2] - c[0, :2]
        lat = ls.left_boundary[len(ls.left_boundary) // 2, :2] - ls.right_boundary[len(ls.right_boundary) // 2, :2]
        assert d[0] * lat[1] - d[1] * lat[0] > 0 or np.linalg.norm(d) < 1.0


def test_lanelet_types_neighbours_and_heights():
    m = _map(KARLSRUHE)
    types = {ls.lane_type for ls in m.hd_map.lane_segments.values()}
    assert types == {"VEHICLE", "BIKE"}
    assert len(m.hd_map.pedestrian_crossings) == 8
    lanes = m.hd_map.lane_segments
    pairs = [(k, ls.left_neighbor_id) for k, ls in lanes.items() if ls.left_neighbor_id is not None]
    assert pairs and all(np.array_equal(lanes[k].left_boundary, lanes[n].right_boundary) for k, n in pairs)
    zs = np.concatenate([ls.left_boundary[:, 2] for ls in _map(KASHIWA).hd_map.lane_segments.values()])
    assert zs.min() < -1.0 and zs.max() > 1.0  # Autoware nodes carry ele
    flagged = [ls for ls in _map(KASHIWA).hd_map.lane_segments.values() if ls.is_intersection]
    assert len(flagged) == 38  # the lanelets tagged turn_direction


def test_georef_round_trip_and_heading():
    g = _map(KARLSRUHE).georef
    x, y = g.wgs84_to_local(49.005, 8.43)
    lat, lon = g.local_to_wgs84(x, y)
    assert (float(lat), float(lon)) == pytest.approx((49.005, 8.43), abs=1e-10)
    north = g.enu_heading_to_local(np.pi / 2, 49.005, 8.43)
    x2, y2 = g.wgs84_to_local(49.006, 8.43)
    assert north == pytest.approx(np.arctan2(y2 - y, x2 - x), abs=1e-5)


def test_detection_by_content_not_name(tmp_path):
    from tests.hdmap_fixtures.apollo_fixture import apollo_map_bytes
    from tests.hdmap_fixtures.opendrive_fixture import opendrive_xml

    assert detect_format("x.bin", KASHIWA.read_bytes()) == "lanelet2"
    assert detect_format("x.osm", opendrive_xml().encode()) == "opendrive"
    assert detect_format("x.xodr", apollo_map_bytes()) == "apollo"
    (tmp_path / "map.osm").write_bytes(opendrive_xml().encode())
    assert read_hd_map(tmp_path / "map.osm").format == "opendrive"


@pytest.mark.parametrize(
    "content, problem",
    [
        (lambda: KARLSRUHE.read_bytes()[:200_000], "malformed or truncated Lanelet2 XML"),
        (lambda: b"<?xml version='1.0'?><gpx><trk/></gpx>", "root is <gpx>"),
        (lambda: b"", "empty"),
        (lambda: b"\x08\x96\x01 not a protobuf map \xff\xfe", "not an HD map"),
        (lambda: b"<osm version='0.6'><node id='1' lat='49' lon='8'/></osm>", "no relation tagged type=lanelet"),
        (
            lambda: (
                b"<osm><node id='1' lat='49' lon='8'/><node id='2' lat='49.1' lon='8'/><way id='5'><nd ref='1'/></way>"
                b"<way id='6'><nd ref='1'/><nd ref='2'/></way>"
                b"<relation id='9'><member type='way' ref='5' role='left'/>"
                b"<member type='way' ref='6' role='right'/><tag k='type' v='lanelet'/></relation></osm>"
            ),
            "lanelet 9: its left bound, way 5, has 1 node(s); no geometry",
        ),
    ],
)
def test_malformed_maps_give_one_error_naming_file_and_problem(tmp_path, content, problem):
    p = tmp_path / "bad_map.osm"
    p.write_bytes(content())
    with pytest.raises(HDMapError) as exc:
        read_hd_map(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and problem in msg and "\n" not in msg
    m, reason = try_read_hd_map(p)
    assert m is None and reason == msg


def test_try_read_returns_the_map_or_a_reason(tmp_path):
    m, reason = try_read_hd_map(KASHIWA)
    assert reason is None and m.format == "lanelet2"
    m, reason = try_read_hd_map(tmp_path / "missing.osm")
    assert m is None and "map file not found" in reason


def test_reader_direct_call_matches_detection():
    assert read_lanelet2(KASHIWA).summary() == _map(KASHIWA).summary()
