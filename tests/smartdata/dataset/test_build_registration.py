"""``[imagery] register`` and ``[imagery] offsets_m`` in a pipeline: checked when the file is read (one error naming
the file and the setting), and pipelines that use neither keep the fingerprint of earlier versions."""

import json

import pytest

from smartdata.dataset.pipeline_config import load_pipeline
from smartdata.errors import ConfigError, InputFileError

BASE = '[inputs]\nroots = ["."]\n[imagery]\n'


def test_offsets_and_register_are_read_and_checked(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(BASE)
    plain = load_pipeline(p)
    assert plain.imagery.register == "off" and plain.imagery.offsets_m == ()
    p.write_text(BASE + 'register = "auto"\noffsets_m = {atx = [-1.5, -1], SIM = [0.2, 0.1]}\n')
    cfg = load_pipeline(p)
    assert cfg.imagery.offset_by_city() == {"ATX": (-1.5, -1.0), "SIM": (0.2, 0.1)}
    assert cfg.fingerprint() != plain.fingerprint()
    for bad, match in (
        ("offsets_m = {ATX = [1]}", r"offsets_m ATX must be \[east m, north m\]"),
        ("offsets_m = {XYZ = [1, 2]}", "offsets_m"),
        ("offsets_m = [1, 2]", "must be a table"),
    ):
        p.write_text(BASE + bad + "\n")
        with pytest.raises(InputFileError, match=match):
            load_pipeline(p)
    p.write_text(BASE + 'register = "yes"\n')
    with pytest.raises(ConfigError, match=r"register = 'yes'.*\('off', 'auto'\)"):
        load_pipeline(p)


def test_the_sample_pipeline_fingerprint_does_not_depend_on_where_the_clone_lies(tmp_path):
    from tests.conftest import ROOT

    here = load_pipeline(ROOT / "pipelines" / "sample.toml")
    moved = tmp_path / "elsewhere" / "pipelines"
    moved.mkdir(parents=True)
    (moved / "sample.toml").write_text((ROOT / "pipelines" / "sample.toml").read_text())
    there = load_pipeline(moved / "sample.toml")
    assert there.cache_root != here.cache_root
    assert here.fingerprint() == there.fingerprint() == "73aaebfa7880c75e"


def test_a_build_from_before_keeps_going_and_another_pipeline_is_refused(tmp_path):
    """Plans written before 2026-12-24 carry a fingerprint that held the cache's absolute path."""
    from smartdata.dataset.build import PLAN_FILE, _prepare_out_dir
    from tests.conftest import ROOT

    cfg = load_pipeline(ROOT / "pipelines" / "sample.toml")
    out = tmp_path / "ds"
    (out / PLAN_FILE).parent.mkdir(parents=True)
    legacy = cfg.accepted_fingerprints()[1]
    assert legacy != cfg.fingerprint()
    (out / PLAN_FILE).write_text(json.dumps({"fingerprint": legacy, "tasks": [["a"]]}))
    assert _prepare_out_dir(out, cfg, overwrite=False)["tasks"] == [["a"]]
    (out / PLAN_FILE).write_text(json.dumps({"fingerprint": "0123456789abcdef", "tasks": [["a"]]}))
    with pytest.raises(ConfigError, match="different pipeline"):
        _prepare_out_dir(out, cfg, overwrite=False)
