"""The ground-truth statistics of experiments/diagnostics/gt_statistics.py (issue 29: why test101 ranks differently)."""

import json

import numpy as np
import pytest

from experiments.diagnostics.gt_statistics import chord_deviation_m, gt_statistics


def test_chord_deviation_of_a_straight_and_a_bent_lane():
    straight = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    bent = np.array([[0.0, 0.0], [5.0, 2.0], [10.0, 0.0]])
    assert chord_deviation_m(straight) == pytest.approx(0.0)
    assert chord_deviation_m(bent) == pytest.approx(2.0)


def test_statistics_of_two_frames(tmp_path):
    def lane(i, points):
        return {"id": i, "points": [[x, y, 0.0] for x, y in points]}

    gt = {
        "a": {  # a 20 m straight lane followed by a 5 m curved one
            "lane_centerline": [lane(0, [(0, 0), (10, 0), (20, 0)]), lane(1, [(20, 0), (22.5, 1.5), (25, 0)])],
            "topology_lclc": [[0, 1], [0, 0]],
        },
        "b": {"lane_centerline": [lane(0, [(0, 0), (15, 0), (30, 0)])], "topology_lclc": [[0]]},
    }
    path = tmp_path / "gt_val.json"
    path.write_text(json.dumps(gt))
    s = gt_statistics(path)
    assert s.frames == 2
    assert s.lanes_per_frame == pytest.approx(1.5)
    assert s.curved == pytest.approx(1 / 3)
    assert s.short == pytest.approx(1 / 3)
    assert s.edges_per_lane == pytest.approx(1 / 3)
    bent_length_m = 2 * np.hypot(2.5, 1.5)
    assert s.lane_length_m == pytest.approx((20 + bent_length_m + 30) / 3, rel=1e-5)


def test_precision_at_gt_count_ranks_by_score(tmp_path):
    from experiments.diagnostics.precision_at_gt_count import ranking_figures

    def lane(i, y, conf=None):
        d = {"id": i, "points": [[x, y, 0.0] for x in np.linspace(0, 30, 11)]}
        if conf is not None:
            d["confidence"] = conf
        return d

    gt = {"a": {"lane_centerline": [lane(0, 0.0), lane(1, 10.0)], "topology_lclc": [[0, 0], [0, 0]]}}
    # the top-scored prediction is wrong (20 m off any lane), the next two are right
    pred = {
        "a": {
            "lane_centerline": [lane(0, 30.0, 0.9), lane(1, 0.0, 0.8), lane(2, 10.0, 0.7)],
            "topology_lclc": [[0.0] * 3] * 3,
        }
    }
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    f = ranking_figures(tmp_path / "gt.json", tmp_path / "pred.json")
    assert (f.gt_lanes, f.predictions_per_gt_lane) == (2, 1.5)
    at_1m = f.by_threshold["1.0"]
    assert (at_1m.recall, at_1m.precision_half_n, at_1m.precision_n) == (1.0, 0.0, 0.5)
    assert f.misses_on_road == 0.0  # the top-ranked miss lies 20 m off the road


def test_a_lane_predicted_backwards_counts_as_reversed(tmp_path):
    from experiments.diagnostics.precision_at_gt_count import ranking_figures

    xs = np.linspace(0, 30, 11)
    gt = {
        "a": {
            "lane_centerline": [{"id": i, "points": [[x, 5.0 * i, 0.0] for x in xs]} for i in range(2)],
            "topology_lclc": [[0, 0], [0, 0]],
        }
    }
    backwards = {"id": 0, "confidence": 0.9, "points": [[x, 0.0, 0.0] for x in xs[::-1]]}
    pred = {"a": {"lane_centerline": [backwards], "topology_lclc": [[0.0]]}}
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    f = ranking_figures(tmp_path / "gt.json", tmp_path / "pred.json")
    assert (f.misses_on_road, f.on_road_reversed) == (1.0, 1.0)  # on the road, and reversed


def test_oneway_precision_kinds_and_ranks(tmp_path):
    from experiments.diagnostics.oneway_precision import gt_lane_kinds, oneway_figures

    xs = np.linspace(0, 30, 11)

    def pts(y, backwards=False, bend=0.0):
        x = xs[::-1] if backwards else xs
        return [[float(a), float(y + bend * (a / 30) ** 2 * 30), 0.0] for a in x]

    def lane(i, points, conf=None):
        d = {"id": i, "points": points}
        if conf is not None:
            d["confidence"] = conf
        return d

    # a two-way road (y = 0 forward, y = 3.5 backward), a turn beside it, and a one-way road of two lanes
    two_way = [pts(0.0), pts(3.5, backwards=True)]
    turn = pts(-10.0, bend=1.0)
    kinds = gt_lane_kinds(np.asarray([*two_way, turn])[..., :2])
    assert kinds == ["two_way", "two_way", "turn"]
    assert gt_lane_kinds(np.asarray([pts(0.0), pts(3.5)])[..., :2]) == ["one_way", "one_way"]
    gt = {
        "a": {"lane_centerline": [lane(0, two_way[0]), lane(1, two_way[1])], "topology_lclc": [[0, 0], [0, 0]]},
        "b": {"lane_centerline": [lane(0, pts(0.0))], "topology_lclc": [[0]]},
    }
    pred = {  # the two-way lanes found; on the one-way road a phantom opposite lane outranks the right one
        "a": {
            "lane_centerline": [lane(0, two_way[0], 0.9), lane(1, two_way[1], 0.8)],
            "topology_lclc": [[0.0] * 2] * 2,
        },
        "b": {
            "lane_centerline": [lane(0, pts(3.5, backwards=True), 0.95), lane(1, pts(0.0), 0.1)],
            "topology_lclc": [[0.0] * 2] * 2,
        },
    }
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    f = oneway_figures(tmp_path / "gt.json", tmp_path / "pred.json")
    # N = 3 GT lanes: the N/2 = 1 best is the phantom (0.95), near the one-way lane, a miss
    assert f.by_kind["one_way"].gt_share == pytest.approx(1 / 3)
    assert f.by_kind["one_way"].top_share == pytest.approx(1.0)
    assert f.by_kind["one_way"].precision_3m == pytest.approx(0.0)
    assert (f.one_way_misses_beside, f.one_way_misses_reversed) == (1, 0)  # drawn as if the road were two-way
    assert f.det_without_one_way[1] == 1 and f.det_with_one_way[1] == 1
    assert f.det_without_one_way[0] == pytest.approx(1.0)
    assert f.det_with_one_way[0] < 1.0
