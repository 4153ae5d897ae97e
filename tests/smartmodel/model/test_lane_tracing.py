"""Lanes traced in the dense maps (the satellite proposals): on exact maps the traced lanes are the lanes,
cut where lanes end, linked where one continues another; the model seeds its query slots with them."""

import numpy as np
import pytest
import torch

from smartmodel.config import get_config
from smartmodel.data.dense_targets import rasterise_lanes
from smartmodel.data.point_norm import denormalise_points
from smartmodel.errors import ModelConfigError
from smartmodel.evaluation.frechet import frechet_pair
from smartmodel.model.build import build
from smartmodel.model.lane_tracing import TraceSettings, trace_lanes, traced_proposals


def _lane(x0, x1, y, n=11):
    return np.stack([np.linspace(x0, x1, n), np.full(n, y), np.zeros(n)], axis=1)


def _maps(lanes, h=62, w=31):
    t = rasterise_lanes(np.stack(lanes), h, w)
    return t["heat"], t["ends"], t["direction"], t["offset"]


def test_exact_maps_trace_the_lanes_cut_at_their_ends_and_linked():
    # a lane that ends at x = 5 where its successor starts, and an oncoming lane 3.5 m to the left
    first, second, oncoming = _lane(-45, 5, -1.75), _lane(5, 45, -1.75), _lane(45, -45, 1.75)
    traced = trace_lanes(*_maps([first, second, oncoming]))
    assert len(traced) == 3
    best = []
    for gt in (first, second, oncoming):
        d = [frechet_pair(gt, p) for p in traced.points_m]
        best.append(int(np.argmin(d)))
        assert min(d) < 1.0, (gt[[0, -1]], d)
    i, j, k = best
    assert traced.topology[i, j] == 1 and traced.topology.sum() == 1  # first → second, nothing else
    assert (traced.confidence > 0.5).all() and traced.points_m.shape == (3, 11, 3)


def test_a_curved_lane_is_followed_and_no_heat_traces_nothing():
    a = np.linspace(0, np.pi / 2, 40)
    arc = np.stack([-30 + 25 * np.sin(a), -20 + 25 * (1 - np.cos(a)), 0 * a], axis=1)  # turns left by 90°
    idx = np.linspace(0, 39, 11).round().astype(int)
    traced = trace_lanes(*_maps([arc[idx]]))
    assert len(traced) == 1 and frechet_pair(arc[idx], traced.points_m[0]) < 1.0  # as the evaluator: 11 points each
    heat, ends, direction, offset = _maps([arc[idx]])
    assert len(trace_lanes(heat * 0, ends, direction, offset)) == 0


def test_traced_proposals_batch_the_lanes_for_the_decoder():
    eps = 1e-4
    maps = [_maps([_lane(-45, 45, -1.75)]), _maps([_lane(-45, 45, -1.75)])]
    maps[1] = (maps[1][0] * 0, *maps[1][1:])  # the second frame has no lane
    dense = {
        "heat": torch.logit(torch.tensor(np.stack([f[0] for f in maps])).clamp(eps, 1 - eps))[:, None],
        "ends": torch.logit(torch.tensor(np.stack([f[1] for f in maps])).clamp(eps, 1 - eps))[:, None],
        "direction": torch.tensor(np.stack([f[2] for f in maps])),
        "offset": torch.tensor(np.stack([f[3] for f in maps])),
    }
    p = traced_proposals(dense, k=8)
    assert p["proposals"].shape == (2, 8, 11, 3) and p["proposal_mask"].sum(1).tolist() == [1, 0]
    lane = denormalise_points(p["proposals"][0, 0]).numpy()
    assert frechet_pair(_lane(-45, 45, -1.75), lane) < 1.0
    assert (p["proposals"][1] == 0.5).all() and p["proposal_conf"][1].sum() == 0


def test_satellite_proposal_slots_follow_the_sd_ones_within_the_queries():
    sat = build(get_config("smart_tiny", modality="sat", dense_aux=True, sat_proposals=20))[0]
    both = build(get_config("smart_tiny", modality="both", dense_aux=True, sat_proposals=20))[0]
    sd = build(get_config("smart_tiny", modality="sd", dense_aux=True, sat_proposals=20))[0]
    assert (sat.decoder.num_sd, sat.decoder.num_sat) == (0, 20)
    assert (both.decoder.num_sd, both.decoder.num_sat) == (32, 16)  # 48 queries: 32 SD proposals, 16 traced lanes
    assert sd.decoder.num_sat == 0  # no image, no traced lanes
    with pytest.raises(ModelConfigError, match="dense_aux"):
        get_config("smart_tiny", dense_aux=False, sat_proposals=8)


def test_axis_walk_keeps_a_lane_whole_where_the_direction_map_flips_and_orients_it_by_vote():
    # one 90 m lane running +x; a band of cells across it, a quarter of its length, points backwards (as a trained
    # field's direction does on one lane cell in ten)
    lane = _lane(-45, 45, -1.75)
    heat, ends, direction, offset = _maps([lane])
    flipped = direction.copy()
    rows = slice(10, 26)  # rows run along x: 16 of the 62 rows (26 m)
    flipped[:, rows] = -flipped[:, rows]
    plain = trace_lanes(heat, ends, flipped, offset)
    assert min(frechet_pair(lane, p) for p in plain.points_m) > 5.0  # the plain walk breaks the lane at the flip
    axis = trace_lanes(heat, ends, flipped, offset, settings=TraceSettings(axis_walk=True))
    assert len(axis) == 1 and frechet_pair(lane, axis.points_m[0]) < 1.0  # whole, and running +x
    # when most of the cells point backwards, the vote turns the whole lane round
    mostly_back = -flipped
    back = trace_lanes(heat, ends, mostly_back, offset, settings=TraceSettings(axis_walk=True))
    assert len(back) == 1 and frechet_pair(lane[::-1], back.points_m[0]) < 1.0


def test_trace_axis_reaches_the_models_tracing(monkeypatch):
    import smartmodel.model.smart as smart
    from tests.smartmodel.model.test_model import MICRO, synthetic_batch

    seen = []
    real = smart.traced_proposals
    monkeypatch.setattr(smart, "traced_proposals", lambda *a, **kw: seen.append(kw["settings"]) or real(*a, **kw))
    for axis in (False, True):
        cfg = get_config("smart_tiny", **MICRO, modality="sat", dense_aux=True, sat_proposals=4, trace_axis=axis)
        model = build(cfg)[0].eval()
        with torch.no_grad():
            model(synthetic_batch(cfg=cfg))
    assert [s.axis_walk for s in seen] == [False, True]
    assert get_config("smart_small", modality="sat").trace_axis  # the recipe traces along the axis
    assert not get_config("smart_small", modality="sd").trace_axis  # no image, no tracing
    assert not get_config("smart_paper_plain", modality="sat").trace_axis  # the paper's model as published
