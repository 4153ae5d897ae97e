"""``smart eval``: input forms (JSON, official pickle) and clear errors."""

import json
import pickle

import numpy as np
import pytest

from tests.conftest import CASES, smart

EXPECTED = json.loads((CASES / "expected.json").read_text())["cases"]


@pytest.fixture()
def case_files(tmp_path):
    case = json.loads((CASES / "v013_empty_frames_mixed.json").read_text())
    gt = {"/".join(f["token"]): dict(f["gt"], city=("ATX" if i % 2 else "PIT")) for i, f in enumerate(case["frames"])}
    pred = {"/".join(f["token"]): f["pred"] for f in case["frames"]}
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    sub = {
        "method": "test",
        "results": {
            tuple(f["token"]): {
                "predictions": {
                    "lane_centerline": [
                        dict(l, points=np.asarray(l["points"], np.float32)) for l in f["pred"]["lane_centerline"]
                    ],
                    "topology_lclc": np.asarray(f["pred"]["topology_lclc"], np.float32).reshape(
                        len(f["pred"]["lane_centerline"]), len(f["pred"]["lane_centerline"])
                    ),
                    "traffic_element": [],
                    "topology_lcte": np.zeros((len(f["pred"]["lane_centerline"]), 0)),
                }
            }
            for f in case["frames"]
        },
    }
    with open(tmp_path / "sub.pkl", "wb") as fh:
        pickle.dump(sub, fh)
    return tmp_path, gt, pred


def test_json_and_pickle_give_devkit_numbers(case_files):
    d, _, _ = case_files
    exp = EXPECTED["v013_empty_frames_mixed"]
    for pred in ("pred.json", "sub.pkl"):
        r = smart("eval", "--gt", d / "gt.json", "--pred", d / pred, "--json")
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["DET_l"] == pytest.approx(exp["DET_l"], abs=1e-6)
        assert out["TOP_ll"] == pytest.approx(exp["TOP_ll"], abs=1e-6)
        assert set(out["DET_l_per_threshold"]) == {"1.0", "2.0", "3.0"}
        assert set(out["TOP_ll_per_threshold"]) == {"1.0", "2.0", "3.0"}


def test_by_city_and_ols(case_files):
    d, _, _ = case_files
    r = smart(
        "eval",
        "--gt",
        d / "gt.json",
        "--pred",
        d / "pred.json",
        "--json",
        "--by",
        "city",
        "--det-t",
        "0.5",
        "--top-lt",
        "0.25",
    )
    out = json.loads(r.stdout)
    assert set(out["by"]) == {"ATX", "PIT"}
    assert out["by"]["ATX"]["n_gt"] + out["by"]["PIT"]["n_gt"] == out["n_gt"]
    assert out["OLS"] == pytest.approx(0.25 * (out["DET_l"] + 0.5 + out["TOP_ll"] ** 0.5 + 0.5))
    table = smart("eval", "--gt", d / "gt.json", "--pred", d / "pred.json", "--by", "city")
    assert "DET_l" in table.stdout and "ATX" in table.stdout


def _error(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    line = r.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    for n in needles:
        assert n in line, line


def test_missing_prediction_frame(case_files):
    d, gt, pred = case_files
    pred.pop(next(iter(pred)))
    (d / "p2.json").write_text(json.dumps(pred))
    _error(smart("eval", "--gt", d / "gt.json", "--pred", d / "p2.json"), "no prediction entry")


def test_wrong_shapes_and_nans(case_files):
    d, gt, pred = case_files
    k = next(k for k, v in pred.items() if v["lane_centerline"])
    bad = json.loads(json.dumps(pred))
    bad[k]["lane_centerline"][0]["points"] = [[1.0, 2.0]] * 11
    (d / "p.json").write_text(json.dumps(bad))
    _error(smart("eval", "--gt", d / "gt.json", "--pred", d / "p.json"), k, "shape (11, 2)")
    bad = json.loads(json.dumps(pred))
    bad[k]["topology_lclc"] = [[0.0]]
    (d / "p.json").write_text(json.dumps(bad))
    _error(smart("eval", "--gt", d / "gt.json", "--pred", d / "p.json"), "topology_lclc has shape (1, 1)")
    bad = json.loads(json.dumps(pred))
    bad[k]["lane_centerline"][0]["points"][3][0] = float("nan")
    (d / "p.json").write_text(json.dumps(bad).replace("NaN", "NaN"))
    _error(smart("eval", "--gt", d / "gt.json", "--pred", d / "p.json"), "NaN")
    bad = json.loads(json.dumps(pred))
    del bad[k]["lane_centerline"][0]["confidence"]
    (d / "p.json").write_text(json.dumps(bad))
    _error(smart("eval", "--gt", d / "gt.json", "--pred", d / "p.json"), "confidence")


def test_convert_to_npz_scores_the_same_and_keeps_cities(case_files):
    d, _, _ = case_files
    r = smart("convert", d / "gt.json", "--gt", "--out", d / "gt.npz")
    assert r.returncode == 0 and "frames → " in r.stderr, r.stderr
    r = smart("convert", d / "sub.pkl", "--out", d / "pred.npz")
    assert r.returncode == 0, r.stderr
    by_form = {}
    for gt, pred in (("gt.json", "pred.json"), ("gt.npz", "pred.npz")):
        r = smart("eval", "--gt", d / gt, "--pred", d / pred, "--json", "--by", "city")
        assert r.returncode == 0, r.stderr
        by_form[gt] = json.loads(r.stdout)
    a, b = by_form["gt.json"], by_form["gt.npz"]
    assert (a["DET_l"], a["TOP_ll"]) == (b["DET_l"], b["TOP_ll"])
    assert set(a["by"]) == {"ATX", "PIT"} and a["by"] == b["by"]  # the per-frame city went through .npz
    r = smart("convert", d / "pred.json", "--gt", "--out", d / "x.npz")  # predictions are not ground truth
    assert r.returncode == 2 and "x.npz" not in {p.name for p in d.iterdir()}
