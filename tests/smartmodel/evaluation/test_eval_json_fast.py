"""The simdjson fast path for JSON lane sets equals the general path bit for bit, and gives way to it for anything
irregular, so that every error still names the file, the frame and the lane."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smartdata.json_map_writer import JsonMapWriter
from smartmodel.errors import EvaluationInputError
from smartmodel.evaluation import io as eval_io
from smartmodel.evaluation import json_fast
from smartmodel.evaluation.io import load_lane_sets, read_json
from smartmodel.evaluation.json_fast import lane_sets_from_json, lane_sets_from_json_file
from smartmodel.evaluation.mapping import lane_sets_from_mapping
from tests.conftest import CASES

CASE_IDS = sorted(p.stem for p in CASES.glob("v0*.json"))


def general(path: Path, is_gt: bool):
    """The general path (msgspec + mapping), as ``load_lane_sets`` takes it when the fast path gives way."""
    return lane_sets_from_mapping(read_json(path), is_gt, str(path))


def without_fast_path(monkeypatch, path: Path, is_gt: bool):
    """What ``load_lane_sets`` gave before the fast path: ``(lane sets, None)`` or ``(None, the exception)``."""
    with monkeypatch.context() as m:
        m.setattr(json_fast, "simdjson", None)
        try:
            return load_lane_sets(path, is_gt), None
        except Exception as exc:  # noqa: BLE001 - whatever it was, it must stay the same
            return None, exc


def assert_identical(got: dict, want: dict) -> None:
    assert list(got) == list(want)
    for key, w in want.items():
        g = got[key]
        assert g.frame_key == w.frame_key and g.meta == w.meta, key
        assert type(g.points) is type(w.points), key
        if isinstance(w.points, np.ndarray):
            assert g.points.dtype == w.points.dtype and g.points.shape == w.points.shape, key
            assert g.points.tobytes() == w.points.tobytes(), key
        else:  # ragged lanes: one array each
            assert len(g.points) == len(w.points), key
            for gp, wp in zip(g.points, w.points):
                assert gp.dtype == wp.dtype and gp.shape == wp.shape and gp.tobytes() == wp.tobytes(), key
        for a, b in ((g.topology_lclc, w.topology_lclc), (g.confidence, w.confidence)):
            if b is None:
                assert a is None, key
            else:
                assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), key


def fast_equals_general(path: Path, is_gt: bool) -> dict:
    fast = lane_sets_from_json_file(path, is_gt)
    assert fast is not None, f"{path.name}: the fast path gave way"
    assert_identical(fast, general(path, is_gt))
    return fast


def write_mapping(path: Path, frames: dict, indent: bool = True) -> Path:
    if indent:
        with JsonMapWriter(path) as w:  # the bytes `smart predict` writes
            for key, frame in frames.items():
                w.write(key, frame)
    else:
        path.write_text(json.dumps(frames, separators=(",", ":")))
    return path


def case_frames(case_id: str) -> tuple[dict, dict]:
    case = json.loads((CASES / f"{case_id}.json").read_text())
    gt = {"/".join(f["token"]): dict(f["gt"], city="ATX" if i % 2 else "PIT") for i, f in enumerate(case["frames"])}
    pred = {"/".join(f["token"]): f["pred"] for f in case["frames"]}
    return gt, pred


@pytest.mark.parametrize("case_id", CASE_IDS)
def test_real_cases_read_bit_identically(tmp_path, case_id):
    gt, pred = case_frames(case_id)
    for indent in (True, False):
        fast_equals_general(write_mapping(tmp_path / f"gt{indent}.json", gt, indent), True)
        fast_equals_general(write_mapping(tmp_path / f"pred{indent}.json", pred, indent), False)


def test_all_cases_are_read_and_include_ragged_and_empty_frames(tmp_path):
    assert len(CASE_IDS) == 17
    shapes = set()
    for case_id in CASE_IDS:
        _, pred = case_frames(case_id)
        sets = fast_equals_general(write_mapping(tmp_path / f"{case_id}.json", pred), False)
        shapes |= {"list" if isinstance(s.points, list) else "array" for s in sets.values()}
        shapes |= {"empty" for s in sets.values() if len(s) == 0}
    assert shapes == {"list", "array", "empty"}


def generated_frames(rng, frames: int, is_gt: bool) -> dict:
    out = {}
    for f in range(frames):
        n = int(rng.integers(0, 7))
        p = int(rng.choice([2, 11, 11, 20]))
        pts = rng.normal(scale=30, size=(n, p, 3))
        pts[:, 0, 0] = np.round(pts[:, 0, 0])  # some whole numbers, written as 12.0
        lanes = [{"id": i, "points": pts[i].tolist()} for i in range(n)]
        for lane in lanes[:2]:
            lane["points"][-1] = [int(v) for v in np.round(lane["points"][-1])]  # JSON integers
        if n:
            lanes[0]["points"][0] = [-0.0, 1e-310, 123456789.123456789]  # negative zero, a subnormal, many digits
            lanes[-1]["points"][0] = [2**64 - 1, -(2**63), 2**53 + 1]  # 64-bit integers, rounded to doubles
        if is_gt:
            topology = (rng.random((n, n)) < 0.3).astype(int).tolist()
        else:
            for lane in lanes:
                lane["confidence"] = float(rng.random())
            if n:
                lanes[-1]["confidence"] = 1  # an integer score
            topology = np.round(rng.random((n, n)), 4).tolist()
        frame = {"lane_centerline": lanes, "topology_lclc": topology}
        if f % 3 == 0:
            frame["city"] = "ATX"
            frame["scenario_id"] = f"s{f}"
        if f % 4 == 1:
            del frame["topology_lclc"]  # flagged topology_missing when it has lanes
        if f % 5 == 2:
            frame["topology_lclc"] = None if f % 2 else []  # scored as no links
        out[f"val/{f:05d}/{315900000000000000 + f}"] = frame
    return out


@pytest.mark.parametrize("is_gt", [True, False])
def test_generated_frames_read_bit_identically(tmp_path, is_gt):
    frames = generated_frames(np.random.default_rng(3), 60, is_gt)
    sets = fast_equals_general(write_mapping(tmp_path / "a.json", frames), is_gt)
    assert any(s.meta.get("topology_missing") for s in sets.values())
    fast_equals_general(write_mapping(tmp_path / "b.json", frames, indent=False), is_gt)


def test_official_layouts_and_unused_arrays_keep_the_fast_path(tmp_path):
    frames = generated_frames(np.random.default_rng(4), 12, False)
    for frame in frames.values():
        n = len(frame["lane_centerline"])
        frame["traffic_element"] = []
        frame["topology_lcte"] = [[0.0] * 2 for _ in range(n)]  # arrays the evaluator does not use: counted
        frame["scenario_id"] = ["s", [1]]  # meta is kept as it is, arrays too
    wrapped = {"method": "m", "authors": ["a", "b"], "results": {k: {"predictions": v} for k, v in frames.items()}}
    path = tmp_path / "submission.json"
    path.write_text(json.dumps(wrapped))
    fast_equals_general(path, False)
    gt = {
        k: {"annotation": v, "sensor": {"K": [[1, 0], [0, 1]]}}
        for k, v in generated_frames(np.random.default_rng(5), 8, True).items()
    }
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(gt))
    fast_equals_general(path, True)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@pytest.mark.filterwarnings("ignore:overflow encountered in cast:RuntimeWarning")
@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=4), min_size=0, max_size=4),
    scores=st.lists(st.one_of(finite, st.integers(-(2**63), 2**64 - 1)), min_size=20, max_size=20),
)
def test_any_numbers_read_bit_identically(tmp_path_factory, points, scores):
    """Any finite double (repr round trip) or 64-bit integer: the float32 points and float64 scores agree."""
    n = len(points)
    lanes = [{"points": [list(p) for p in lane], "confidence": scores[i]} for i, lane in enumerate(points)]
    topology = [[scores[(i * n + j) % len(scores)] for j in range(n)] for i in range(n)]
    path = tmp_path_factory.mktemp("h") / "p.json"
    path.write_text(json.dumps({"f": {"lane_centerline": lanes, "topology_lclc": topology}}))
    try:
        want = general(path, False)
    except EvaluationInputError:  # e.g. a double beyond float32 becomes inf: the fast path gives way, same error
        assert lane_sets_from_json_file(path, False) is None
        return
    assert_identical(lane_sets_from_json_file(path, False), want)


def lane(points, confidence=0.5):
    return {"id": 0, "points": points, "confidence": confidence}


P3 = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
IRREGULAR = {
    # shapes that a flat buffer would hide: as_buffer flattens any nesting
    "two_coordinates": ({"f": {"lane_centerline": [lane(P3), lane([[1, 2], [3, 4, 5, 6]])]}}, False),
    "deeper_balanced": ({"f": {"lane_centerline": [lane([[[], 1, 2], [[1, 2], 3, 4]])]}}, False),
    "deeper_single": ({"f": {"lane_centerline": [lane([[[1], 2, 3], [4, 5, 6]])]}}, False),
    "ragged_topology": ({"f": {"lane_centerline": [lane(P3)] * 2, "topology_lclc": [[0, 1, 0], [1]]}}, False),
    "deeper_topology": ({"f": {"lane_centerline": [lane(P3)] * 2, "topology_lclc": [[[0], 1], [[1], 0]]}}, False),
    "topology_wrong_shape": ({"f": {"lane_centerline": [lane(P3)] * 2, "topology_lclc": [[0] * 3] * 3}}, False),
    "topology_number": ({"f": {"lane_centerline": [lane(P3)] * 2, "topology_lclc": 1}}, False),
    "topology_not_01": ({"f": {"lane_centerline": [{"points": P3}] * 2, "topology_lclc": [[0, 0.5], [0, 0]]}}, True),
    "topology_for_no_lanes": ({"f": {"lane_centerline": [], "topology_lclc": [[1]]}}, False),
    "non_numeric_point": ({"f": {"lane_centerline": [lane(P3), lane([["a", 2, 3], [4, 5, 6]])]}}, False),
    "bool_point": ({"f": {"lane_centerline": [lane([[True, 2, 3], [4, 5, 6]])]}}, False),
    "null_point": ({"f": {"lane_centerline": [lane([[None, 2, 3], [4, 5, 6]])]}}, False),
    "object_point": ({"f": {"lane_centerline": [lane([{"x": 1, "y": 2, "z": 3}, [4, 5, 6]])]}}, False),
    "string_point": ({"f": {"lane_centerline": [lane(["abc", [4, 5, 6]])]}}, False),
    "number_point": ({"f": {"lane_centerline": [lane([1, 2, 3])]}}, False),
    "empty_lane": ({"f": {"lane_centerline": [lane(P3), lane([])]}}, False),
    "one_point_gt": ({"f": {"lane_centerline": [{"points": [[1, 2, 3]]}]}}, True),
    "no_points": ({"f": {"lane_centerline": [lane(P3), {"id": 1, "confidence": 0.1}]}}, False),
    "no_confidence": ({"f": {"lane_centerline": [lane(P3), {"id": 1, "points": P3}]}}, False),
    "string_confidence": ({"f": {"lane_centerline": [lane(P3, "high")]}}, False),
    "null_confidence": ({"f": {"lane_centerline": [lane(P3, None)]}}, False),
    "bool_confidence": ({"f": {"lane_centerline": [lane(P3, True)]}}, False),
    "bare_point_lists": ({"f": {"lane_centerline": [P3, P3], "topology_lclc": [[0, 1], [0, 0]]}}, True),
    "no_lane_centerline": ({"f": {"lanes": []}}, False),
    "lane_centerline_object": ({"f": {"lane_centerline": {"0": P3}}}, False),
    "frame_not_object": ({"f": [1, 2]}, False),
    "top_level_array": ([{"lane_centerline": []}], False),
    "results_not_object": ({"results": [1], "f": {"lane_centerline": []}}, False),
    "bracket_in_a_string": ({"f": {"city": "A[1]", "lane_centerline": [lane(P3)]}}, False),
    "array_in_a_lane": ({"f": {"lane_centerline": [dict(lane(P3), left=[[0, 0, 0]])]}}, False),
    "big_integer": ({"f": {"lane_centerline": [lane([[2**70, 2, 3], [4, 5, 6]])]}}, False),
}
RAW_IRREGULAR = {
    "nan_token": (b'{"f": {"lane_centerline": [{"points": [[NaN, 2, 3], [4, 5, 6]], "confidence": 0.5}]}}', False),
    "infinity_token": (b'{"f": {"lane_centerline": [{"points": [[1, 2, 3], [4, 5, Infinity]]}]}}', True),
    "out_of_range": (b'{"f": {"lane_centerline": [{"points": [[1e400, 2, 3], [4, 5, 6]], "confidence": 1}]}}', False),
    "nan_confidence": (b'{"f": {"lane_centerline": [{"points": [[1, 2, 3]], "confidence": NaN}]}}', False),
    "duplicate_points": (
        b'{"f": {"lane_centerline": [{"points": [[1, 2, 3]], "points": [[7, 8, 9]], "confidence": 1}]}}',
        False,
    ),
    "duplicate_topology": (b'{"f": {"lane_centerline": [], "topology_lclc": [[1]], "topology_lclc": []}}', False),
    "duplicate_frame": (  # the first value's arrays are in the file but not in the dict: the count differs
        b'{"a": {"lane_centerline": [{"points": [[1, 2, 3]], "confidence": 1}]}, "b": {"lane_centerline": []},'
        b' "a": {"lane_centerline": [{"points": [[4, 5, 6]], "confidence": 0.5}]}}',
        False,
    ),
    "truncated": (b'{"f": {"lane_centerline": [', False),
    "not_json": (b"lanes", False),
    "empty_file": (b"", False),
}


def irregular_file(tmp_path: Path, name: str) -> tuple[Path, bool]:
    path = tmp_path / f"{name}.json"
    if name in RAW_IRREGULAR:
        raw, is_gt = RAW_IRREGULAR[name]
        path.write_bytes(raw)
    else:
        data, is_gt = IRREGULAR[name]
        path.write_text(json.dumps(data))
    return path, is_gt


@pytest.mark.parametrize("name", sorted(IRREGULAR) + sorted(RAW_IRREGULAR))
def test_irregular_files_take_the_general_path(tmp_path, monkeypatch, name):
    path, is_gt = irregular_file(tmp_path, name)
    assert lane_sets_from_json_file(path, is_gt) is None
    if name != "empty_file":
        assert lane_sets_from_json(path.read_bytes(), is_gt) is None
    want, error = without_fast_path(monkeypatch, path, is_gt)
    if error is None:
        assert_identical(load_lane_sets(path, is_gt), want)  # valid, only not regular: the same lane sets
        return
    with pytest.raises(type(error)) as info:
        load_lane_sets(path, is_gt)
    assert str(info.value) == str(error)


@pytest.mark.parametrize(
    "name, message",
    [
        ("two_coordinates", r"frame f: prediction lane 1 has non-numeric points"),
        ("deeper_single", r"frame f: prediction lane 0 has non-numeric points"),
        ("topology_wrong_shape", r"frame f: prediction topology_lclc has shape \(3, 3\), need \(2, 2\)"),
        ("topology_not_01", r"frame f: ground-truth topology_lclc must be 0/1"),
        ("ragged_topology", r"frame f: prediction topology_lclc is not a \(2, 2\) matrix of numbers"),
        ("non_numeric_point", r"frame f: prediction lane 1 has non-numeric points"),
        ("empty_lane", r"frame f: prediction lane 1 points have shape \(0,\), need \[k>=1, 3\]"),
        ("no_points", r"frame f: prediction lane 1 has no 'points'"),
        ("no_confidence", r"frame f: prediction lane 1 has no 'confidence'"),
        ("string_confidence", r"frame f: prediction lane 0 has a non-numeric confidence"),
        ("no_lane_centerline", r"frame 'f' has no 'lane_centerline' list"),
        ("top_level_array", r"expected a mapping of frame keys to frames"),
        ("nan_token", r"frame f: prediction lane 0 has NaN or infinite points"),
        ("infinity_token", r"frame f: ground truth lane 0 has NaN or infinite points"),
        ("out_of_range", r"frame f: prediction lane 0 has NaN or infinite points"),
        ("nan_confidence", r"frame f: prediction lane 0 has a NaN confidence"),
        ("truncated", r"cannot read \("),
        ("empty_file", r"cannot read \("),
    ],
)
def test_errors_name_the_file_frame_and_lane(tmp_path, name, message):
    path, is_gt = irregular_file(tmp_path, name)
    with pytest.raises(EvaluationInputError, match=rf"^{path}: {message}"):
        load_lane_sets(path, is_gt)


def test_as_buffer_flattens_any_nesting_so_the_reader_checks_shapes():
    """Why the reader counts: pysimdjson's as_buffer accepts ragged and nested arrays without a word."""
    simdjson = pytest.importorskip("simdjson")
    parser = simdjson.Parser()
    flat = np.frombuffer(parser.parse(b"[[1, 2], [3, [4]], []]").as_buffer(of_type="d"))
    np.testing.assert_array_equal(flat, [1, 2, 3, 4])


def test_regular_files_never_decode_to_python_lists(tmp_path, monkeypatch):
    gt, pred = case_frames("v016_large_realistic")
    gt_path, pred_path = write_mapping(tmp_path / "gt.json", gt), write_mapping(tmp_path / "pred.json", pred)
    want = general(gt_path, True), general(pred_path, False)

    def no_general_path(path):
        raise AssertionError(f"{path}: took the general path")

    monkeypatch.setattr(eval_io, "read_json", no_general_path)
    assert_identical(load_lane_sets(gt_path, True), want[0])
    assert_identical(load_lane_sets(pred_path, False), want[1])


def test_irregular_files_are_read_by_the_general_path(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(eval_io, "read_json", lambda path: calls.append(path) or read_json(path))
    path, _ = irregular_file(tmp_path, "duplicate_points")
    got = load_lane_sets(path, False)
    assert calls == [path]
    np.testing.assert_array_equal(got["f"].points, [[[7, 8, 9]]])  # the last value of a repeated key, as dict


def test_without_simdjson_every_file_takes_the_general_path(tmp_path, monkeypatch):
    _, pred = case_frames("v015_mixed_everything")
    path = write_mapping(tmp_path / "pred.json", pred)
    want = lane_sets_from_json_file(path, False)
    monkeypatch.setattr(json_fast, "simdjson", None)
    assert lane_sets_from_json_file(path, False) is None
    assert_identical(load_lane_sets(path, False), want)


def test_many_frames_reuse_one_parser(tmp_path):
    """Frames are parsed one by one by one parser: no proxy may outlive its frame (pysimdjson refuses to reparse)."""
    frames = generated_frames(np.random.default_rng(6), 400, False)
    sets = fast_equals_general(write_mapping(tmp_path / "p.json", frames), False)
    assert len(sets) == 400
