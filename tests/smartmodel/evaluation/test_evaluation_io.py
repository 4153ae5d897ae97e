"""Evaluator input and output: the three file forms agree, arrays in, clear errors, no torch, no import loop."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from smartmodel.errors import EvaluationInputError
from smartmodel.evaluation import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.evaluation.io import load_lane_sets
from smartmodel.evaluation.json_arrays import square_matrix, stack_lanes
from smartmodel.evaluation.lanes_npz import NpzLaneWriter
from smartmodel.evaluation.write import write_ground_truth, write_predictions
from tests.conftest import CASES, ROOT

EVALUATION = ROOT / "src" / "smartmodel" / "evaluation"


def case_json(case_id):
    case = json.loads((CASES / f"{case_id}.json").read_text())
    gt = {"/".join(f["token"]): dict(f["gt"], city=("ATX" if i % 2 else "PIT")) for i, f in enumerate(case["frames"])}
    pred = {"/".join(f["token"]): f["pred"] for f in case["frames"]}
    return gt, pred


def summary(res):
    return res.DET_l, res.TOP_ll, res.DET_l_per_threshold, res.TOP_ll_per_threshold, res.matches


@pytest.mark.parametrize("case_id", ["v013_empty_frames_mixed", "v015_mixed_everything", "v016_large_realistic"])
def test_json_npz_and_pickle_score_the_same(tmp_path, case_id):
    gt, pred = case_json(case_id)
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    want = evaluate(
        load_lane_sets(tmp_path / "gt.json", True), load_lane_sets(tmp_path / "pred.json", False), by="city"
    )
    for suffix in (".npz", ".pkl"):
        assert write_predictions(tmp_path / f"pred{suffix}", pred) == len(pred)
        write_ground_truth(tmp_path / f"gt{suffix}", gt)
        for g in ("gt.json", f"gt{suffix}"):
            got = evaluate(
                load_lane_sets(tmp_path / g, True), load_lane_sets(tmp_path / f"pred{suffix}", False), by="city"
            )
            assert summary(got) == summary(want), (g, suffix)
            assert {k: summary(v) for k, v in got.by_group.items()} == {k: summary(v) for k, v in want.by_group.items()}


def test_from_arrays_equals_the_json_form():
    gt, pred = case_json("v016_large_realistic")
    from_json = {k: LaneSet.build(k, f["lane_centerline"], f["topology_lclc"], False) for k, f in pred.items()}
    from_arrays = {
        k: LaneSet.from_arrays(
            k,
            np.array([l["points"] for l in f["lane_centerline"]], dtype=np.float64),
            np.array(f["topology_lclc"]),
            [l["confidence"] for l in f["lane_centerline"]],
        )
        for k, f in pred.items()
    }
    gt_sets = {
        k: LaneSet.from_arrays(k, [np.array(l["points"]) for l in f["lane_centerline"]], f["topology_lclc"])
        for k, f in gt.items()
    }
    assert all(s.points.dtype == np.float32 and s.points.ndim == 3 for s in from_arrays.values())
    assert summary(evaluate(gt_sets, from_arrays)) == summary(evaluate(gt_sets, from_json))


def test_fast_list_conversion_equals_numpy():
    rng = np.random.default_rng(0)
    lanes = (rng.normal(size=(7, 11, 3)) * 30).tolist()
    np.testing.assert_array_equal(stack_lanes(lanes), np.asarray(lanes, dtype=np.float32))
    rows = rng.random((5, 5)).tolist()
    np.testing.assert_array_equal(square_matrix(rows, 5), np.asarray(rows))
    assert stack_lanes([[[1, 2, 3]] * 11, [[1, 2]] * 11]) is None  # a point of two coordinates
    assert stack_lanes([[[1, 2, 3]] * 11, [[1, 2, 3]] * 4]) is None  # ragged: lane by lane
    assert stack_lanes([[["a", 2, 3]] * 11]) is None
    assert square_matrix([[0, 1], [1]], 2) is None and square_matrix([[0, 1], [1, 0]], 3) is None


def test_ragged_lanes_round_trip_through_npz(tmp_path):
    lanes = [np.arange(33, dtype=np.float32).reshape(11, 3), np.ones((4, 3), np.float32), np.zeros((1, 3), np.float32)]
    pred = {
        "a/1": LaneSet.from_arrays("a/1", lanes, np.eye(3) * 0.9, [0.9, 0.5, 0.1]),
        "a/2": LaneSet.from_arrays("a/2", np.zeros((0, 11, 3)), None, np.zeros(0)),
    }
    write_predictions(tmp_path / "p.npz", pred)
    back = load_lane_sets(tmp_path / "p.npz", is_gt=False)
    assert list(back) == ["a/1", "a/2"] and len(back["a/2"]) == 0
    for want, got in zip(lanes, back["a/1"].points):
        np.testing.assert_array_equal(want, got)
    np.testing.assert_array_equal(back["a/1"].topology_lclc, np.float32(0.9) * np.eye(3))
    np.testing.assert_array_equal(back["a/1"].confidence, [0.9, 0.5, 0.1])


def test_from_arrays_checks_shapes_and_values():
    pts = np.zeros((3, 11, 3))
    with pytest.raises(EvaluationInputError, match=r"frame f: 2 confidences for 3 predicted lanes"):
        LaneSet.from_arrays("f", pts, None, [0.1, 0.2])
    bad = pts.copy()
    bad[2, 4, 1] = np.nan
    with pytest.raises(EvaluationInputError, match="prediction lane 2 has NaN"):
        LaneSet.from_arrays("f", bad, None, [0.1, 0.2, 0.3])
    with pytest.raises(EvaluationInputError, match=r"topology_lclc has shape \(2, 2\), need \(3, 3\)"):
        LaneSet.from_arrays("f", pts, np.zeros((2, 2)))
    with pytest.raises(EvaluationInputError, match="ground-truth topology_lclc must be 0/1"):
        LaneSet.from_arrays("f", pts, np.full((3, 3), 0.5))
    with pytest.raises(EvaluationInputError, match=r"ground truth lane 0 points have shape \(1, 3\), need \[n>=2, 3\]"):
        LaneSet.from_arrays("f", np.zeros((3, 1, 3)))
    with pytest.raises(EvaluationInputError, match="lane 1 has no 'points'"):
        LaneSet.build("f", [{"points": [[0, 0, 0]] * 2}, {"id": 1}], None, True)


def test_file_errors_name_the_file(tmp_path):
    gt, pred = case_json("v013_empty_frames_mixed")
    write_ground_truth(tmp_path / "gt.npz", gt)
    with pytest.raises(EvaluationInputError, match=r"gt\.npz: has no 'confidence' array"):
        load_lane_sets(tmp_path / "gt.npz", is_gt=False)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(EvaluationInputError, match=r"other\.npz: not a lane-set file .*write_predictions"):
        load_lane_sets(tmp_path / "other.npz", is_gt=False)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(EvaluationInputError, match=r"junk\.npz: cannot read as \.npz"):
        load_lane_sets(tmp_path / "junk.npz", is_gt=False)
    k = next(k for k, v in pred.items() if v["lane_centerline"])
    pred[k]["lane_centerline"][0]["points"][3][0] = float("nan")
    (tmp_path / "nan.json").write_text(json.dumps(pred))  # a NaN token: msgspec rejects it, the fallback reads it
    with pytest.raises(EvaluationInputError, match=rf"nan\.json: frame {k}: prediction lane 0 has NaN"):
        load_lane_sets(tmp_path / "nan.json", is_gt=False)
    with pytest.raises(EvaluationInputError, match=r"p\.csv: unknown lane-set format '\.csv'"):
        write_predictions(tmp_path / "p.csv", pred)
    with pytest.raises(EvaluationInputError, match="is not predictions"):
        with NpzLaneWriter(tmp_path / "mixed.npz", is_gt=False) as w:
            w.write("a", LaneSet.from_arrays("a", np.zeros((1, 2, 3))))
    assert not (tmp_path / "mixed.npz").exists() and not list(tmp_path.glob(".tmp-mixed*"))


def test_evaluation_imports_no_torch(tmp_path):
    gt, pred = case_json("v013_empty_frames_mixed")
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    write_predictions(tmp_path / "pred.npz", pred)
    code = (
        "import sys\n"
        "from smartmodel.evaluation.evaluate import evaluate\n"
        "from smartmodel.evaluation.io import load_lane_sets\n"
        "from smartmodel.evaluation.report import print_table\n"
        "from smartmodel.evaluation.write import write_predictions\n"
        f"g = load_lane_sets({str(tmp_path / 'gt.json')!r}, True)\n"
        f"p = load_lane_sets({str(tmp_path / 'pred.npz')!r}, False)\n"
        f"write_predictions({str(tmp_path / 'again.json')!r}, p)\n"
        "print_table(evaluate(g, p))\n"
        "assert 'torch' not in sys.modules, 'the evaluator imported torch'\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "DET_l" in r.stdout


def _relative_imports(path: Path) -> set[str]:
    """Sibling modules a module imports, at module level or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            out.add(node.module or "")
    return out


def test_evaluation_modules_have_no_import_loop():
    graph = {p.stem: _relative_imports(p) for p in EVALUATION.glob("*.py")}
    state: dict[str, str] = {}

    def visit(m, chain):
        if state.get(m) == "open":
            raise AssertionError(f"import loop: {' -> '.join(chain + [m])}")
        if state.get(m) == "done" or m not in graph:
            return
        state[m] = "open"
        for dep in graph[m]:
            visit(dep, chain + [m])
        state[m] = "done"

    for m in graph:
        visit(m, [])
    assert "shard_gt" not in graph["mapping"] and "io" not in graph["shard_gt"]
