"""Shared fixtures: the real sample data copied into ``data/samples`` (never ``../shared``)."""

from __future__ import annotations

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
