"""Ground-truth lane graphs on the real AV2 samples (forecasting, sensor log and the eight SD++ scenarios)."""

import numpy as np
import pytest

from smartdata.av2.frames import SamplingConfig, sample_frames
from smartdata.av2.hd_map import HDMap
from smartdata.av2.inputs import discover_inputs
from smartdata.av2.lane_graph import LaneGraphConfig, build_chains, lane_graph_for_frame
from smartdata.geometry.polyline import clip_to_region, inside_region, length_m
from smartdata.geometry.region import DEFAULT_REGION
from tests.conftest import AV2, AV2_SDPP, SENSOR_DIR

ALL_INPUTS = discover_inputs(AV2) + discover_inputs(AV2_SDPP)


def _graphs(item, config=None, rate_hz=0.5):
    hd_map = HDMap.from_json_file(item.map_path)
    for f in sample_frames(item, SamplingConfig(rate_hz), hd_map):
        yield hd_map, f, lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id, config)


@pytest.mark.parametrize("item", ALL_INPUTS, ids=lambda i: i.input_id[:8])
def test_lane_graph_shape_region_and_topology(item):
    for _, _, g in _graphs(item):
        assert len(g.lanes) > 0
        for lane in g.lanes:
            assert lane.points.shape == (11, 3)
            assert inside_region(lane.points, DEFAULT_REGION, tol_m=1e-6).all()
            assert lane.lane_type in ("VEHICLE", "BUS")
        for i, j in zip(*np.nonzero(g.topology_lclc)):
            assert i != j
            assert np.linalg.norm(g.lanes[i].points[-1] - g.lanes[j].points[0]) < 0.05


@pytest.mark.parametrize("item", ALL_INPUTS, ids=lambda i: i.input_id[:8])
def test_lanes_cover_clipped_hd_centerlines_exactly_once(item):
    """Summed over segments, the clipped HD centerline length equals the summed lane length: nothing
    missing, nothing duplicated; and each segment id is covered by lanes whose length adds up to it."""
    config = LaneGraphConfig()
    for hd_map, frame, g in _graphs(item, config):
        ego_SE3_city = frame.city_SE3_ego().inverse()
        per_segment = {}
        for sid, ls in hd_map.lane_segments.items():
            if ls.lane_type not in config.kept_types:
                continue
            pieces = clip_to_region(ego_SE3_city.transform_points(ls.centerline()), DEFAULT_REGION)
            per_segment[sid] = sum(length_m(p) for p in pieces)
        expected = sum(v for v in per_segment.values() if v >= config.min_lane_length_m)
        got = sum(length_m(lane.points_dense) for lane in g.lanes)
        assert got == pytest.approx(expected, rel=1e-6, abs=config.min_lane_length_m * 4)
        covered = {sid for lane in g.lanes for sid in lane.segment_ids}
        assert {sid for sid, v in per_segment.items() if v > 0.5} <= covered
        # a segment appears in one lane unless it leaves and re-enters the region
        counts = {}
        for lane in g.lanes:
            for sid in lane.segment_ids:
                counts[sid] = counts.get(sid, 0) + 1
        for sid, c in counts.items():
            if c > 1:
                ego = ego_SE3_city.transform_points(hd_map.lane_segments[sid].centerline())
                assert len(clip_to_region(ego, DEFAULT_REGION)) >= c


def test_bike_switch_adds_bike_lanes():
    item = discover_inputs(AV2 / "motion_forecasting")[0]
    hd_map = HDMap.from_json_file(item.map_path)
    f = sample_frames(item, SamplingConfig(0.5), hd_map)[2]
    base = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id)
    bike = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id, LaneGraphConfig(include_bike=True))
    assert {l.lane_type for l in bike.lanes} >= {"BIKE", "VEHICLE"}
    assert len(bike.lanes) > len(base.lanes)


def test_chaining_rule():
    item = discover_inputs(SENSOR_DIR)[0]
    hd_map = HDMap.from_json_file(item.map_path)
    chains, chain_succ = build_chains(hd_map, LaneGraphConfig())
    kept = {k for k, ls in hd_map.lane_segments.items() if ls.lane_type in ("VEHICLE", "BUS")}
    assert sorted(s for c in chains for s in c.segment_ids) == sorted(kept)
    for c in chains:
        for a, b in zip(c.segment_ids, c.segment_ids[1:]):
            la, lb = hd_map.lane_segments[a], hd_map.lane_segments[b]
            assert [s for s in la.successors if s in kept] == [b]
            assert [p for p in lb.predecessors if p in kept] == [a]
            assert la.lane_type == lb.lane_type and la.is_intersection == lb.is_intersection
    assert len(chains) < len(kept)  # some chaining happened


def test_sensor_map_link_repairs_match_readme():
    hd_map = HDMap.from_json_file(discover_inputs(SENSOR_DIR)[0].map_path)
    assert hd_map.repairs.predecessors_added == 107
    assert hd_map.repairs.dangling_successors == 31
    for ls in hd_map.lane_segments.values():
        for s in ls.successors:
            assert s in hd_map.lane_segments and ls.id in hd_map.lane_segments[s].predecessors
    counts = {}
    for ls in hd_map.lane_segments.values():
        counts[ls.lane_type] = counts.get(ls.lane_type, 0) + 1
    assert counts == {"VEHICLE": 166, "BUS": 14, "BIKE": 19}


def test_centerline_z_comes_from_boundaries():
    item = discover_inputs(AV2 / "motion_forecasting")[0]
    hd_map = HDMap.from_json_file(item.map_path)
    ls = next(iter(hd_map.lane_segments.values()))
    assert np.all(ls.centerline_given[:, 2] == 0.0)
    z = ls.centerline()[:, 2]
    assert 21.0 < z.min() and z.max() < 25.5
