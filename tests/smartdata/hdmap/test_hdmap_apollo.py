"""Apollo base_map.bin: a map written by a hand-made wire encoder, read back exactly."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Transformer

from smartdata.hdmap.apollo import read_apollo
from smartdata.hdmap.detect import read_hd_map
from smartdata.hdmap.errors import HDMapError
from tests.hdmap_fixtures import apollo_fixture as fx


@pytest.fixture(scope="module")
def apollo(tmp_path_factory):
    return read_apollo(fx.write_apollo(tmp_path_factory.mktemp("ap") / "base_map.bin"))


def test_lanes_types_and_geometry(apollo):
    lanes = {apollo.native_ids[k]: ls for k, ls in apollo.hd_map.lane_segments.items()}
    assert set(lanes) == {"a", "b", "c", "d", "bike"}  # the sidewalk is no lane
    assert lanes["bike"].lane_type == "BIKE" and lanes["a"].lane_type == "VEHICLE"
    pts = fx.lane_points()
    for name in ("a", "b", "c", "d"):
        assert np.array_equal(lanes[name].centerline(), np.array(pts[name])), name
    assert np.allclose(lanes["a"].left_boundary[:, 1] - lanes["a"].right_boundary[:, 1], 3.5)
    c = lanes["c"].centerline()
    assert np.allclose(np.hypot(c[:, 0] - fx.E0 - 100, c[:, 1] - fx.N0 - fx.R_M), fx.R_M)
    assert lanes["b"].is_intersection and not lanes["a"].is_intersection


def test_links_from_successors_and_predecessors(apollo):
    n = apollo.native_ids
    lanes = {n[k]: ls for k, ls in apollo.hd_map.lane_segments.items()}
    assert [n[s] for s in lanes["a"].successors] == ["b"]
    assert [n[s] for s in lanes["c"].successors] == ["d"]  # stated only as d's predecessor
    assert [n[p] for p in lanes["b"].predecessors] == ["a"]


def test_summary_and_projection(apollo):
    s = apollo.summary()
    assert (s.format, s.lanes, s.successors) == ("apollo", 4, 3)
    expected_km = (50 + 50 + np.pi / 2 * fx.R_M + 30) / 1000
    assert s.lane_km == pytest.approx(expected_km, rel=2e-3)  # the arc is a 12-chord polygon
    to_ll = Transformer.from_crs(fx.PROJ, "EPSG:4326", always_xy=True)
    w, south = to_ll.transform(fx.E0, fx.N0 - 1.75)
    e, north = to_ll.transform(fx.E0 + 100 + fx.R_M + 1.75, fx.N0 + fx.R_M + 30)
    assert np.allclose(s.bbox_lonlat, (w, south, e, north), atol=1e-6)


def test_not_a_map_and_missing_projection(tmp_path):
    p = tmp_path / "base_map.bin"
    p.write_bytes(b"\x0a\x05hello\x22\x03abc")  # valid protobuf, but field 1 is no Header and field 4 no Lane
    with pytest.raises(HDMapError, match=r"base_map\.bin: not an Apollo map"):
        read_apollo(p)
    p.write_bytes(b"\xff\xff\xff\xff\xff\xff")
    with pytest.raises(HDMapError, match=r"base_map\.bin: not an HD map"):
        read_hd_map(p)
    fx.write_apollo(p, proj=None)
    with pytest.raises(HDMapError, match="the Apollo header has no projection"):
        read_apollo(p)


def test_lane_without_geometry(tmp_path):
    lane = fx._id(1, "empty") + fx.f_enum(12, fx.CITY_DRIVING)
    p = tmp_path / "base_map.bin"
    p.write_bytes(fx.apollo_map_bytes() + fx.f_bytes(4, lane))
    with pytest.raises(HDMapError, match="lane 'empty' has no geometry"):
        read_hd_map(p)
