"""A build through a tile server that injects faults (500s, bursts of 429, stalled answers past the client's
timeout, truncated bodies, HTML error pages) gives the rows of a build through the same server without faults;
a source answering nothing but errors stops the prefetch after its first answers."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from smartdata.errors import SourceError
from smartdata.tiles.http_fetcher import FAIL_FAST_AFTER, TileFetcher
from smartdata.tiles.loopback_server import FaultConfig, TileServer
from smartdata.tiles.provider import open_tile_provider
from smartdata.tiles.sources import XYZTemplateSource
from smartdata.tiles.tile_math import TileId
from tests.conftest import copy_scenarios, smart, write_pipeline

FAULTS = FaultConfig(
    fail_rate=0.15, rate_429=0.15, truncate_rate=0.1, html_rate=0.05, slow_rate=0.05, slow_ms=1500, seed=3
)


def test_a_build_through_a_faulty_tile_server_gives_the_rows_of_a_clean_one(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[1])
    r = smart("dataset", "build", write_pipeline(tmp_path / "sim.toml", [root], sim_cache), "--out", tmp_path / "sim")
    assert r.returncode == 0, r.stderr[-2000:]
    label = pq.read_table(tmp_path / "sim" / "shards", columns=["sat_source"]).column("sat_source")[0].as_py()
    provider = open_tile_provider(str(sim_cache / "sim_imagery" / label.rsplit(":", 1)[1]))
    digests = {}
    with TileServer(provider, "jpg") as srv:
        for name, faults in (("faulty", FAULTS), ("clean", FaultConfig())):
            srv.faults = faults
            pipe = write_pipeline(tmp_path / f"{name}.toml", [root], tmp_path / f"cache_{name}", srv.url_template)
            pipe.write_text(
                pipe.read_text().replace(
                    "res_m_per_px = 0.2", "res_m_per_px = 0.2\nretry_base_delay_s = 0.01\ntimeout_s = 0.5"
                )
            )
            r = smart("dataset", "build", pipe, "--out", tmp_path / name, "--workers", "1", "--no-preview")
            assert r.returncode == 0, r.stderr[-2000:]
            manifest = json.loads((tmp_path / name / "manifest.json").read_text())
            assert manifest["counts"]["frames_skipped"] == 0
            digests[name] = sorted(s["sha256"] for s in manifest["shards"])
            if name == "faulty":
                faults_served = sum(n for k, n in srv.log.outcomes.items() if k != "ok")
                assert faults_served >= 3, srv.log.outcomes
    assert digests["faulty"] == digests["clean"]


def test_a_source_that_answers_only_errors_stops_after_its_first_answers(tmp_path):
    from tests.sat_fixtures import coordinate_provider

    with TileServer(coordinate_provider(), "png", faults=FaultConfig(fail_rate=1.0)) as srv:
        fetcher = TileFetcher(XYZTemplateSource(srv.url_template), None, workers=2, sleep=lambda s: None)
        fetcher.policy = type(fetcher.policy)(max_attempts=2, base_delay_s=0.0)
        with pytest.raises(SourceError, match=r"answered HTTP 500 to each of its first \d+ tile requests"):
            fetcher.prefetch([TileId(20, x, 7) for x in range(500)], fail_fast_after=FAIL_FAST_AFTER)
        assert srv.log.requests <= 2 * (FAIL_FAST_AFTER + 2)  # not 1000: two attempts of the first tiles only
