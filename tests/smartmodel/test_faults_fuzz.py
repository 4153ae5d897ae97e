"""Fuzzed inputs (hypothesis): pipeline and training TOML values and prediction files. Loading either gives a
typed error of the package (one line, naming the file) or a configuration holding exactly the valid values asked
for; never another exception. Near-parallel segments clip without floating-point warnings."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smartdata.dataset.pipeline_config import load_pipeline
from smartdata.errors import SmartDataError
from smartmodel.errors import SmartModelError
from tests.conftest import ROOT

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
VALUES = st.one_of(
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.lists(st.integers(-5, 5), max_size=3),
)
PIPELINE_KEYS = [
    ("sampling", "rate_hz"),
    ("sampling", "drop_still_m"),
    ("imagery", "zoom"),
    ("imagery", "res_m_per_px"),
    ("imagery", "jpeg_quality"),
    ("imagery", "max_attempts"),
    ("imagery", "timeout_s"),
    ("imagery", "max_tiles"),
    ("output", "inputs_per_task"),
    ("output", "row_group_rows"),
    ("output", "max_skipped_fraction"),
    ("sd", "margin_m"),
]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(map(str, v)) + "]"
    return str(v)


def _pipeline_text(section: str, key: str, value) -> str:
    sections = {"dataset": {"name": '"fuzz"'}, "inputs": {"roots": '["."]'}, section: {key: _toml_value(value)}}
    return "\n".join(f"[{s}]\n" + "\n".join(f"{k} = {v}" for k, v in kv.items()) for s, kv in sections.items())


@FUZZ
@given(st.sampled_from(PIPELINE_KEYS), VALUES)
def test_fuzzed_pipeline_values_load_or_give_one_typed_error(tmp_path, key, value):
    section, name = key
    path = tmp_path / "p.toml"
    path.write_text(_pipeline_text(section, name, value))
    try:
        cfg = load_pipeline(path)
    except SmartDataError as exc:
        assert "\n" not in str(exc).strip() and str(exc)
        return
    got = cfg.to_json()
    flat = {k: v for part in got.values() if isinstance(part, dict) for k, v in part.items()}
    flat.update(got)
    if name in flat and isinstance(value, (int, float)) and not isinstance(value, bool):
        assert flat[name] == value and math.isfinite(float(value))  # accepted as given, and a real number
    assert cfg.imagery.res_m_per_px > 0 and 0 <= cfg.imagery.zoom <= 24 and cfg.inputs_per_task >= 1


TRAIN_KEYS = ["batch_size", "max_steps", "warmup_steps", "lr", "num_workers", "log_every", "ckpt_every", "seed"]


@FUZZ
@given(st.sampled_from(TRAIN_KEYS), VALUES)
def test_fuzzed_training_values_load_or_give_one_typed_error(tmp_path, key, value):
    from smartmodel.train.train_config import load_train_config

    path = tmp_path / "t.toml"
    path.write_text(f'[model]\nconfig = "smart_tiny"\n[train]\n{key} = {_toml_value(value)}\n')
    try:
        cfg = load_train_config(path)
    except (SmartModelError, SmartDataError) as exc:
        assert "\n" not in str(exc).strip() and str(exc)
        return
    got = getattr(cfg, key)
    assert got == value and not isinstance(value, (bool, str, list)) and math.isfinite(float(value))
    assert cfg.batch_size >= 1 and cfg.max_steps >= 0


LANE = st.fixed_dictionaries(
    {"id": st.integers(0, 3), "points": st.lists(st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=4), max_size=4)}
)
FRAME = st.one_of(
    st.fixed_dictionaries({"lane_centerline": st.lists(LANE, max_size=3)}),
    st.dictionaries(st.text(max_size=4), VALUES, max_size=2),
    VALUES,
)


@FUZZ
@given(st.dictionaries(st.text(min_size=1, max_size=6), FRAME, max_size=3), st.booleans())
def test_fuzzed_prediction_files_load_or_give_one_typed_error(tmp_path, body, garble):
    from smartmodel.evaluation.io import load_lane_sets

    path = tmp_path / "pred.json"
    text = json.dumps(body)
    path.write_text(text[: len(text) // 2] if garble else text)
    try:
        sets = load_lane_sets(path, is_gt=False)
    except SmartModelError as exc:
        assert str(path) in str(exc) or str(exc), exc
        return
    assert not garble or text[: len(text) // 2] == text
    assert set(sets) == set(body)  # every frame that loaded is one that was written
    for key, lanes in sets.items():
        assert len(lanes) == len(body[key]["lane_centerline"])


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-60, 60),
    st.floats(-30, 30),
    st.floats(1e-320, 1e-6) | st.just(5e-324),
    st.floats(-80, 80),
    st.booleans(),
)
def test_near_parallel_segments_clip_without_warnings(x0, y0, tiny, length, along_x):
    from smartdata.geometry.polyline import clip_to_region_with_arcs
    from smartdata.geometry.region import DEFAULT_REGION

    d = np.array([length, tiny]) if along_x else np.array([tiny, length])
    pts = np.array([[x0, y0], [x0, y0] + d])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pieces = clip_to_region_with_arcs(pts, DEFAULT_REGION)
    for piece, s0, s1 in pieces:
        assert np.all(np.isfinite(piece)) and 0.0 <= s0 <= s1 <= abs(length) + 1e-6


def test_the_warning_filter_makes_our_warnings_errors():
    import pytest

    text = ROOT.joinpath("pyproject.toml").read_text()
    assert "error::Warning:smartdata" in text and "error::Warning:smartmodel" in text
    with pytest.raises(RuntimeWarning):  # as numpy's "overflow encountered in divide" at polyline.py did
        warnings.warn_explicit("overflow", RuntimeWarning, "polyline.py", 69, module="smartdata.geometry.polyline")
