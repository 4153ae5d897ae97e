"""Junction connectors: the lanes through a simulated world's intersections come back from the lanes around them."""

from __future__ import annotations

import numpy as np
import pytest

from smartdata.geometry.polyline import resample_by_arc_length
from smartdata.sim.road_network import generate_network
from smartdata.sim.world_map import build_world_map
from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.model.postprocess.junction_connectors import ConnectorSettings, complete_junctions

WHOLE_MAP = ConnectorSettings(max_lanes=100_000, min_score=0.0)


@pytest.fixture(scope="module")
def world_lanes():
    """A 500 m simulated world's lane segments: points [N, 11, 3], successor matrix, intersection flags."""
    segs = list(build_world_map(generate_network(3, size_m=500.0))["lane_segments"].values())
    index = {s["id"]: k for k, s in enumerate(segs)}
    pts = np.stack(
        [resample_by_arc_length(np.array([[p["x"], p["y"], p["z"]] for p in s["centerline"]]), 11) for s in segs]
    ).astype(np.float32)
    topo = np.zeros((len(segs), len(segs)), np.int8)
    for k, s in enumerate(segs):
        for succ in s["successors"]:
            topo[k, index[succ]] = 1
    return pts, topo, np.array([s["is_intersection"] for s in segs])


def _max_dist_m(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``[A, B]`` largest point-to-point distance between lanes with the same number of points."""
    return np.linalg.norm(a[:, None, :, :2] - b[None, :, :, :2], axis=-1).max(axis=-1)


def test_connectors_come_back_with_their_links(world_lanes):
    pts, topo, in_junction = world_lanes
    arms = np.nonzero(~in_junction)[0]
    scores = np.full(len(arms), 0.9)
    out_pts, out_scores, out_topo = complete_junctions(
        pts[arms], scores, topo[np.ix_(arms, arms)].astype(float), WHOLE_MAP
    )
    n = len(arms)
    made = out_pts[n:]
    assert len(made) and np.all(out_scores[n:] == pytest.approx(0.25 * 0.9))
    truth = np.nonzero(in_junction)[0]
    dist = _max_dist_m(pts[truth], made)  # [true connector, made connector]
    best = dist.argmin(axis=1)
    found = dist[np.arange(len(truth)), best] < 0.5
    assert found.mean() > 0.85, f"{found.mean():.2f} of {len(truth)} junction connectors recovered within 0.5 m"
    arm_of = {int(a): k for k, a in enumerate(arms)}
    for t, m in zip(truth[found], best[found]):  # each recovered connector joins the lanes the true one joins
        before = [arm_of[int(i)] for i in np.nonzero(topo[:, t])[0]]
        after = [arm_of[int(j)] for j in np.nonzero(topo[t])[0]]
        assert out_topo[before, n + m].tolist() == [1.0] * len(before)
        assert out_topo[n + m, after].tolist() == [1.0] * len(after)
        assert out_topo[n + m].sum() == len(after) and out_topo[:, n + m].sum() == len(before)
    # the original predictions and their links are untouched
    assert np.array_equal(out_pts[:n], pts[arms]) and np.array_equal(out_topo[:n, :n], topo[np.ix_(arms, arms)])


def test_connectors_lift_topology_on_the_evaluator(world_lanes):
    pts, topo, in_junction = world_lanes
    gt = {"w": LaneSet.from_arrays("w", pts, topo)}
    arms = np.nonzero(~in_junction)[0]
    scores = np.linspace(0.9, 0.5, len(arms))
    without = LaneSet.from_arrays("w", pts[arms], topo[np.ix_(arms, arms)].astype(float), scores)
    c_pts, c_scores, c_topo = complete_junctions(pts[arms], scores, topo[np.ix_(arms, arms)].astype(float), WHOLE_MAP)
    with_conn = LaneSet.from_arrays("w", c_pts, c_topo, c_scores)
    before, after = evaluate(gt, {"w": without}), evaluate(gt, {"w": with_conn})
    assert after.TOP_ll > before.TOP_ll + 0.2 and after.DET_l > before.DET_l + 0.1


def test_no_connector_for_u_turns_lanes_leaving_or_continuations():
    straight = np.linspace([0.0, 0.0, 0.0], [20.0, 0.0, 0.0], 11)
    lanes = np.stack(
        [
            straight,  # 0: arrives at x = 20 heading east
            straight[::-1] + [0.0, 3.5, 0.0],  # 1: leaves x = 20 heading west (a U-turn from 0)
            straight + [21.0, 0.0, 0.0],  # 2: continues 1 m after 0 (below min_gap_m: a continuation)
            straight + [-40.0, 10.0, 0.0],  # 3: ends 22 m before 0 starts, offset by 10 m
        ]
    ).astype(np.float32)
    _, _, topo = complete_junctions(lanes, np.full(4, 0.8), np.zeros((4, 4)))
    into = {int(c): int(i) for i, c in zip(*np.nonzero(topo[:4, 4:]))}
    out_of = {int(c): int(j) for c, j in zip(*np.nonzero(topo[4:, :4]))}
    joined = {(into[c], out_of[c]) for c in into}
    assert joined == {(3, 0)}  # 3 ends 22 m behind 0's start, heading its way: the only junction here


def test_duplicates_are_joined_once_and_low_scores_not_at_all():
    arrive = np.linspace([0.0, 0.0, 0.0], [20.0, 0.0, 0.0], 11)
    leave = np.linspace([40.0, 0.0, 0.0], [60.0, 0.0, 0.0], 11)
    lanes = np.stack([arrive, arrive + [0.0, 0.3, 0.0], leave]).astype(np.float32)
    pts, scores, topo = complete_junctions(lanes, np.array([0.9, 0.8, 0.7]), np.zeros((3, 3)))
    assert len(pts) == 4 and topo[0, 3] == 1.0 and topo[3, 2] == 1.0 and topo[1, 3] == 0.0
    assert np.allclose(pts[3, :, 1], 0.0, atol=1e-6) and np.allclose(pts[3, [0, -1], 0], [20.0, 40.0])
    assert np.allclose(np.diff(pts[3, :, 0]), 2.0, atol=1e-4)  # equally spaced along the connector
    unchanged = complete_junctions(lanes, np.array([0.9, 0.8, 0.01]), np.zeros((3, 3)))
    assert len(unchanged[0]) == 3


def test_postprocess_appends_connectors_only_when_asked():
    import torch

    from smartmodel.data.point_norm import normalise_points
    from smartmodel.model.postprocess.predictions import to_predictions

    arrive = np.linspace([0.0, 0.0, 0.0], [20.0, 0.0, 0.0], 11)
    leave = np.linspace([40.0, 0.0, 0.0], [60.0, 0.0, 0.0], 11)
    outputs = {
        "pred_logits": torch.tensor([[2.0, 1.0]]),
        "pred_points": normalise_points(torch.tensor(np.stack([arrive, leave])[None], dtype=torch.float32)),
        "pred_topology": torch.full((1, 2, 2), -9.0),
    }
    plain = to_predictions(outputs, ["f"])["f"]
    joined = to_predictions(outputs, ["f"], connectors=ConnectorSettings())["f"]
    assert len(plain["lane_centerline"]) == 2 and len(joined["lane_centerline"]) == 3
    conn = joined["lane_centerline"][2]
    assert conn["points"][0][0] == pytest.approx(20.0, abs=1e-3) and conn["points"][-1][0] == pytest.approx(
        40.0, abs=1e-3
    )
    assert joined["topology_lclc"][0][2] == 1.0 and joined["topology_lclc"][2][1] == 1.0
