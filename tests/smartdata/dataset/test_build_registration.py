"""``[imagery] register`` and ``[imagery] offsets_m`` in a pipeline: checked when the file is read (one error naming
the file and the setting), and pipelines that use neither keep the fingerprint of earlier versions."""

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


def test_the_sample_pipeline_keeps_its_fingerprint():
    from tests.conftest import ROOT

    assert load_pipeline(ROOT / "pipelines" / "sample.toml").fingerprint() == "7df66db3d78be4c9"
