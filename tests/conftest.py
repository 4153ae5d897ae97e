"""Shared fixtures and helpers: the real sample data copied into ``data/samples`` (never ``../shared``), pipelines
over copies of the real SD++ scenarios with a session-wide cache of simulated imagery, and ``smart()``: the one way
a test runs the CLI in a subprocess."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "data" / "samples"
AV2 = SAMPLES / "av2"
AV2_SDPP = SAMPLES / "av2_sdplusplus"
FORECAST_DIR = AV2 / "motion_forecasting" / "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
SENSOR_DIR = AV2 / "sensor" / "val" / "adcf7d18-0510-35b0-a2fa-b4cea13a6d76"
OSM = SAMPLES / "osm"
CASES = SAMPLES / "openlane_v2_cases"
IMAGERY = SAMPLES / "imagery"


def sdpp_scenarios() -> list[Path]:
    return sorted(p for p in AV2_SDPP.iterdir() if p.is_dir())


@pytest.fixture(autouse=True)
def _one_thread():
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass
    yield


@pytest.fixture(scope="session")
def sim_cache(tmp_path_factory):
    """One cache root for the whole session, so simulated imagery of the samples is rendered once."""
    return tmp_path_factory.mktemp("cache")


def copy_scenarios(dst: Path, which: list[int] | None = None) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for i, s in enumerate(sdpp_scenarios()):
        if which is None or i in which:
            shutil.copytree(s, dst / s.name)
    return dst


def write_pipeline(
    path: Path,
    roots: list[Path],
    cache_root: Path,
    imagery: str = "simulated",
    inputs_per_task: int = 1,
    extra: str = "",
) -> Path:
    roots_toml = ", ".join(f'"{r}"' for r in roots)
    path.write_text(
        f"""
[dataset]
name = "test"
cache_root = "{cache_root}"
[inputs]
roots = [{roots_toml}]
[sampling]
rate_hz = 1.0
[sd]
source = "per-input"
[imagery]
source = "{imagery}"
zoom = 20
res_m_per_px = 0.2
[output]
inputs_per_task = {inputs_per_task}
row_group_rows = 8
{extra}
"""
    )
    return path


def smart(*args, **kw):
    """``smart ARGS`` in a subprocess; COLUMNS is set wide, so that messages are not wrapped at a terminal width that
    depends on where the suite runs (paths under pytest-xdist's worker folders are longer)."""
    kw.setdefault("env", {**os.environ, "COLUMNS": "200"})
    return subprocess.run(
        [sys.executable, "-m", "smartmodel.cli", *map(str, args)], capture_output=True, text=True, **kw
    )


def sigint_as_on_a_terminal() -> None:
    """``preexec_fn`` of a child the test will interrupt: a suite started in the background (``make test &``)
    inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler, so the child would never see
    the test's Ctrl-C."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)  # kept across exec, unlike a handler
