"""``smart dataset plan``: its tile counts are what a build then requests; ``max_tiles`` stops before any request."""

import json

import pyarrow.parquet as pq
import pytest

from smartdata.tiles.loopback_server import TileServer
from smartdata.tiles.provider import open_tile_provider
from tests.conftest import copy_scenarios, smart, write_pipeline


@pytest.fixture(scope="module")
def atx(tmp_path_factory, sim_cache):
    """Two Austin scenarios and a folder of simulated Austin tiles to serve."""
    d = tmp_path_factory.mktemp("plan")
    root = copy_scenarios(d / "in", which=[0, 1])
    pipe = write_pipeline(d / "sim.toml", [root], sim_cache)
    r = smart("dataset", "build", pipe, "--out", d / "sim", "--workers", 1, "--no-preview")
    assert r.returncode == 0, r.stderr
    label = pq.read_table(d / "sim" / "shards", columns=["sat_source"]).column("sat_source")[0].as_py()
    folder = sim_cache / "sim_imagery" / label.rsplit(":", 1)[1]
    return d, root, open_tile_provider(str(folder))


def test_plan_counts_are_the_tiles_the_build_requests(tmp_path, atx):
    d, root, provider = atx
    with TileServer(provider, "jpg") as srv:
        pipe = write_pipeline(tmp_path / "p.toml", [root], tmp_path / "cache", imagery=srv.url_template)
        r = smart("dataset", "plan", pipe, "--json", "--workers", 2)
        assert r.returncode == 0, r.stderr
        plan = json.loads(r.stdout)
        assert plan["frames"] == 22 and plan["frames_by_city"] == {"ATX": 22}
        assert plan["tiles_to_fetch"] == plan["tiles_total"] > 0 and plan["tiles_cached"] == 0
        assert srv.log.requests == 0  # planning requests nothing
        r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", 2, "--no-preview")
        assert r.returncode == 0, r.stderr
        assert "tiles to fetch" in r.stderr  # the plan is printed before downloading
        assert srv.log.requests == plan["tiles_to_fetch"] == len(set(srv.log.paths))
        again = json.loads(smart("dataset", "plan", pipe, "--json").stdout)
        assert again["tiles_cached"] == plan["tiles_total"] and again["tiles_to_fetch"] == 0


def test_max_tiles_stops_before_any_request(tmp_path, atx):
    d, root, provider = atx
    with TileServer(provider, "jpg") as srv:
        pipe = write_pipeline(tmp_path / "p.toml", [root], tmp_path / "cache", imagery=srv.url_template)
        pipe.write_text(pipe.read_text().replace("res_m_per_px = 0.2", "res_m_per_px = 0.2\nmax_tiles = 10"))
        r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", 1)
        assert r.returncode == 2 and "max_tiles = 10" in r.stderr and "no tile was requested" in r.stderr
        assert srv.log.requests == 0
        r = smart("dataset", "plan", pipe)
        assert r.returncode == 0 and "max_tiles" in r.stdout + r.stderr
