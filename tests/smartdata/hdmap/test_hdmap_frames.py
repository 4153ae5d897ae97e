"""Drive frames along lanes, GT lane graphs on them, and the SD road list derived from the HD map."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from smartdata.av2.lane_graph import LaneGraphConfig, build_chains, lane_graph_for_frame
from smartdata.errors import ConfigError
from smartdata.geometry.polyline import resample_by_arc_length
from smartdata.hdmap.derived_sd import derived_sd_roads
from smartdata.hdmap.detect import read_hd_map
from smartdata.hdmap.drive_frames import DriveSamplingConfig, sample_drive_frames
from tests.smartdata.hdmap.test_hdmap_readers import KARLSRUHE, KASHIWA


@lru_cache(maxsize=None)
def _map(path):
    return read_hd_map(path)


@lru_cache(maxsize=None)
def _frames(path, both: bool = True):
    return sample_drive_frames(_map(path), DriveSamplingConfig(10.0, both))


def _lane_samples(lane_map, step_m: float = 2.0):
    """(x, y, heading) every ``step_m`` along every vehicle lane."""
    out = []
    for ls in lane_map.vehicle_lanes().values():
        c = ls.centerline()[:, :2]
        n = max(2, int(np.ceil(np.linalg.norm(np.diff(c, axis=0), axis=1).sum() / step_m)) + 1)
        r = resample_by_arc_length(c, n)
        h = np.arctan2(*np.gradient(r, axis=0)[:, ::-1].T)
        out.append(np.column_stack([r, h]))
    return np.concatenate(out)


@pytest.mark.parametrize("path", [KARLSRUHE, KASHIWA])
def test_every_lane_stretch_is_covered_once_per_direction(path):
    frames = _frames(path)
    f = np.array([[fr.city_x_m, fr.city_y_m, fr.city_heading_rad] for fr in frames])
    samples = _lane_samples(_map(path))
    d = np.hypot(samples[:, None, 0] - f[None, :, 0], samples[:, None, 1] - f[None, :, 1])
    dh = np.abs(np.remainder(samples[:, None, 2] - f[None, :, 2] + np.pi, 2 * np.pi) - np.pi)
    covered = np.any((d <= 12.5) & (dh < math.radians(60)), axis=1)
    assert covered.mean() > 0.995, covered.mean()
    # and not many times: kept frames of one direction are never within 7.5 m of each other
    near = (np.hypot(f[:, None, 0] - f[None, :, 0], f[:, None, 1] - f[None, :, 1]) < 7.5) & ~np.eye(len(f), dtype=bool)
    same = np.abs(np.remainder(f[:, None, 2] - f[None, :, 2] + np.pi, 2 * np.pi) - np.pi) < math.radians(45)
    assert not np.any(near & same)


def test_one_frame_per_stretch_without_both_directions():
    both, one = _frames(KARLSRUHE, True), _frames(KARLSRUHE, False)
    assert len(one) < len(both)
    f = np.array([[fr.city_x_m, fr.city_y_m] for fr in one])
    near = (np.hypot(f[:, None, 0] - f[None, :, 0], f[:, None, 1] - f[None, :, 1]) < 7.5) & ~np.eye(len(f), dtype=bool)
    assert not near.any()


def test_frame_ids_stable_unique_and_geo_referenced():
    a = sample_drive_frames(read_hd_map(KARLSRUHE))
    b = sample_drive_frames(read_hd_map(KARLSRUHE))
    assert [f.frame_id for f in a] == [f.frame_id for f in b] and a == b
    assert len({f.frame_id for f in a}) == len(a)
    assert all(f.frame_id.startswith("11561c76_") for f in a)
    lm = _map(KARLSRUHE)
    f = a[10]
    x, y = lm.georef.wgs84_to_local(f.lat_deg, f.lon_deg)
    assert (float(x), float(y)) == pytest.approx((f.city_x_m, f.city_y_m), abs=1e-6)
    assert abs(f.heading_enu_rad - f.city_heading_rad) < math.radians(1)  # small convergence near the centre


def test_sampling_config():
    assert DriveSamplingConfig.from_dict({"spacing_m": 5, "both_directions": False}) == DriveSamplingConfig(5, False)
    with pytest.raises(ConfigError, match="spacing_m"):
        DriveSamplingConfig(0.5)
    with pytest.raises(ConfigError, match="unknown key"):
        DriveSamplingConfig.from_dict({"spacing": 10})


def test_karlsruhe_lane_graph_on_drive_frames():
    lm = _map(KARLSRUHE)
    config = LaneGraphConfig()
    chains = build_chains(lm.hd_map, config)
    edges = 0
    for fr in _frames(KARLSRUHE)[::15]:
        g = lane_graph_for_frame(lm.hd_map, fr.city_SE3_ego(), fr.frame_id, config, _chains=chains)
        assert g.lanes, fr.frame_id
        for lane in g.lanes:
            p = lane.points
            assert p.shape == (11, 3)
            assert np.all(np.abs(p[:, 0]) <= 50 + 1e-6) and np.all(np.abs(p[:, 1]) <= 25 + 1e-6)
        # the ego lane: a lane passes through the origin heading forward
        assert any(np.min(np.hypot(*ln.points_dense[:, :2].T)) < 0.5 for ln in g.lanes), fr.frame_id
        for i, j in zip(*np.nonzero(g.topology_lclc)):
            assert np.linalg.norm(g.lanes[i].points[-1] - g.lanes[j].points[0]) < 1e-6
            edges += 1
    assert edges > 0


def test_derived_sd_roads():
    lm = _map(KARLSRUHE)
    rs = derived_sd_roads(lm)
    assert rs.source.startswith("simulated:") and len(rs) > 10
    again = derived_sd_roads(lm)
    as_lists = lambda s: [(r.lonlat_deg.tolist(), r.tags) for r in s.records]  # noqa: E731
    assert as_lists(rs) == as_lists(again)
    w, s, e, n = lm.summary().bbox_lonlat
    for r in rs.records:
        assert r.tags["highway"] in ("residential", "secondary", "primary")
        assert np.all((r.lonlat_deg[:, 0] > w - 1e-3) & (r.lonlat_deg[:, 0] < e + 1e-3))
        assert np.all((r.lonlat_deg[:, 1] > s - 1e-3) & (r.lonlat_deg[:, 1] < n + 1e-3))
    # every road lies near a vehicle lane (within the lateral degradation plus half a carriageway)
    samples = _lane_samples(lm, 1.0)[:, :2]
    for r in rs.records:
        x, y = lm.georef.wgs84_to_local(r.lonlat_deg[:, 1], r.lonlat_deg[:, 0])
        d = np.min(np.hypot(x[:, None] - samples[None, :, 0], y[:, None] - samples[None, :, 1]), axis=1)
        assert d.max() < 12.0, r.way_id
    assert any(r.tags.get("oneway") == "yes" for r in rs.records) and any("oneway" not in r.tags for r in rs.records)
