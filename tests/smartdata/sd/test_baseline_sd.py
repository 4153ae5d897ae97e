"""The SD-only baseline: lanes by count and direction, connectors where roads meet, evaluable output."""

import numpy as np

from smartdata.sd.baseline import sd_baseline_frame
from smartmodel.evaluation import evaluate
from smartmodel.evaluation.io import lane_sets_from_mapping


def crossing():
    ns = [[-50.0, 0.0], [50.0, 0.0]]  # two-way, 2 lanes, along x
    ew = [[0.0, 25.0], [0.0, -25.0]]  # one-way, 2 lanes, towards -y
    return [ns, ew], ["secondary", "primary"], [2, 2], [False, True]


def test_lanes_follow_counts_and_direction():
    pts, hw, lanes, oneway = crossing()
    out = sd_baseline_frame(pts, hw, lanes, oneway)
    L = [np.array(l["points"]) for l in out["lane_centerline"]]
    assert all(l.shape == (11, 3) for l in L)
    along_x = [l for l in L if abs(l[-1, 0] - l[0, 0]) > 20]
    fwd = [l for l in along_x if l[-1, 0] > l[0, 0]]
    back = [l for l in along_x if l[-1, 0] < l[0, 0]]
    assert fwd and back
    assert all(np.median(l[:, 1]) < 0 for l in fwd)  # right-hand traffic: forward lanes on the right (y < 0)
    assert all(np.median(l[:, 1]) > 0 for l in back)
    along_y = [l for l in L if abs(l[-1, 1] - l[0, 1]) > 10 and abs(l[-1, 0] - l[0, 0]) < 1]
    assert along_y and all(l[-1, 1] < l[0, 1] for l in along_y)  # the one-way road's direction
    assert sorted({round(float(np.median(l[:, 0])), 1) for l in along_y}) == [
        -1.8,
        1.8,
    ]  # two lanes around the polyline
    topo = np.array(out["topology_lclc"])
    n = len(L)
    assert topo.shape == (n, n) and topo.sum() > 0
    for i, j in zip(*np.nonzero(topo)):
        assert np.linalg.norm(L[i][-1] - L[j][0]) < 0.05  # links join an end to a start
    conf = [l["confidence"] for l in out["lane_centerline"]]
    assert len(set(conf)) == len(conf) and all(0 < c < 1 for c in conf)


def test_baseline_scores_against_its_own_geometry():
    """Ground truth made from the same heuristic is recovered exactly: the output is evaluator-ready."""
    pts, hw, lanes, oneway = crossing()
    out = sd_baseline_frame(pts, hw, lanes, oneway)
    gt = {
        "f": {
            "lane_centerline": [{"id": l["id"], "points": l["points"]} for l in out["lane_centerline"]],
            "topology_lclc": out["topology_lclc"],
        }
    }
    res = evaluate(lane_sets_from_mapping(gt, True, "gt"), lane_sets_from_mapping({"f": out}, False, "pred"))
    assert res.DET_l == 1.0 and res.TOP_ll == 1.0


def test_empty_frame():
    out = sd_baseline_frame([], [], [], [])
    assert out == {"lane_centerline": [], "topology_lclc": []}
