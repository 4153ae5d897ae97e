"""The evaluator against the official OpenLane-V2 devkit numbers in data/samples/openlane_v2_cases."""

import json

import numpy as np
import pytest

from smartmodel.evaluation import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.evaluation.frechet import frechet_batch, frechet_pair
from tests.conftest import CASES

EXPECTED = json.loads((CASES / "expected.json").read_text())["cases"]


def load_case(case_id):
    case = json.loads((CASES / EXPECTED[case_id]["case_file"]).read_text())
    gt, pred = {}, {}
    for fr in case["frames"]:
        k = "/".join(fr["token"])
        gt[k] = LaneSet.build(k, fr["gt"]["lane_centerline"], fr["gt"]["topology_lclc"], True)
        pred[k] = LaneSet.build(
            k, fr["pred"]["lane_centerline"], np.asarray(fr["pred"]["topology_lclc"], dtype=np.float32), False
        )
    return gt, pred


@pytest.mark.parametrize("case_id", sorted(EXPECTED))
def test_case_matches_devkit(case_id):
    exp = EXPECTED[case_id]
    gt, pred = load_case(case_id)
    res = evaluate(gt, pred)
    assert res.n_gt == exp["n_gt"] and res.n_pred == exp["n_pred"]
    assert res.matches == exp["matches"]
    assert res.tp_per_threshold == exp["tp_per_threshold"]
    assert res.DET_l == pytest.approx(exp["DET_l"], abs=1e-7)
    for t in ("1.0", "2.0", "3.0"):
        assert res.DET_l_per_threshold[t] == pytest.approx(exp["DET_l_per_threshold"][t], abs=1e-7)
    if exp["tie_sensitive"]:
        variants = [v["TOP_ll"] for v in exp["tie_variants"].values()]
        assert min(variants) - 1e-7 <= res.TOP_ll <= max(variants) + 1e-7
    else:
        assert res.TOP_ll == pytest.approx(exp["TOP_ll"], abs=1e-7)
        for t in ("1.0", "2.0", "3.0"):
            assert res.TOP_ll_per_threshold[t] == pytest.approx(exp["TOP_ll_per_threshold"][t], abs=1e-7)


def test_batched_frechet_equals_reference():
    rng = np.random.default_rng(3)
    for n, m in ((11, 11), (3, 25), (2, 1)):
        a = rng.normal(size=(20, n, 3))
        b = rng.normal(size=(20, m, 3))
        got = frechet_batch(a, b)
        want = [frechet_pair(x, y) for x, y in zip(a, b)]
        np.testing.assert_array_equal(got, want)


def test_frechet_properties():
    a = np.stack([np.linspace(0, 10, 11), np.zeros(11), np.zeros(11)], axis=1)
    assert frechet_pair(a, a + [0, 1.5, 0]) == pytest.approx(1.5)
    assert frechet_pair(a, a[::-1]) >= 10.0
    assert frechet_pair(a, a[::2]) == frechet_pair(a[::2], a)


def test_prediction_order_does_not_matter():
    gt, pred = load_case("v007_fp_mixed_conf")
    base = evaluate(gt, pred)
    rng = np.random.default_rng(0)
    shuffled = {}
    for k, p in pred.items():
        perm = rng.permutation(len(p))
        shuffled[k] = LaneSet(k, [p.points[i] for i in perm], p.topology_lclc[np.ix_(perm, perm)], p.confidence[perm])
    res = evaluate(gt, shuffled)
    assert res.DET_l == base.DET_l and res.TOP_ll == pytest.approx(base.TOP_ll, abs=1e-12)
