"""Per-city SD sources: a state-size file clipped once per city, per-city tables and folders, cities without one."""

import json

import pyarrow.parquet as pq
import pytest

from smartdata.sd.osm_file import read_osm_file
from smartdata.sd.synthetic_extract import write_synthetic_state
from smartdata.shards.reader import DatasetReader
from tests.conftest import copy_scenarios, sdpp_scenarios, smart, write_pipeline

SD_COLUMNS = ["frame_id", "sd_points", "sd_highway", "sd_lanes", "sd_oneway", "sd_way_id", "sd_road_class"]


def _city(scenario_dir) -> str:
    return pq.read_table(next(scenario_dir.glob("scenario_*.parquet")), columns=["city"]).column("city")[0].as_py()


def _real_roads(which: list[int]):
    """Complete ways of the per-scenario extracts (what ``per-input`` reads), merged by way id."""
    recs = {}
    for i in which:
        for r in read_osm_file(next(sdpp_scenarios()[i].glob("*.osm"))).records:
            recs[r.way_id] = r
    return list(recs.values())


def _sd_rows(ds) -> dict:
    return {r["frame_id"]: r for r in DatasetReader(ds).iter_rows(columns=SD_COLUMNS)}


def _build(tmp_path, name, roots, cache, sd_lines: str, workers: int = 1):
    pipe = write_pipeline(tmp_path / f"{name}.toml", roots, cache)
    text = pipe.read_text()
    text = text.replace('[sd]\nsource = "per-input"\n', sd_lines)
    pipe.write_text(text)
    r = smart("dataset", "build", pipe, "--out", tmp_path / name, "--workers", workers, "--no-preview")
    assert r.returncode == 0, r.stderr
    return tmp_path / name, json.loads((tmp_path / name / "manifest.json").read_text())


ATX, PIT = 0, 7  # sdpp_scenarios() indices: 194e339a (austin), f5ccb9d1 (pittsburgh)


@pytest.fixture(scope="module")
def two_cities(tmp_path_factory):
    d = tmp_path_factory.mktemp("cities")
    assert _city(sdpp_scenarios()[ATX]) == "austin" and _city(sdpp_scenarios()[PIT]) == "pittsburgh"
    root = copy_scenarios(d / "in", which=[ATX, PIT])
    osm = d / "osm"
    write_synthetic_state(osm / "texas.osm.pbf", _real_roads([ATX]), 5000, span_km=300)
    write_synthetic_state(osm / "pennsylvania.osm.pbf", _real_roads([PIT]), 5000, span_km=300)
    return d, root, osm


def test_state_file_per_city_table_gives_the_per_input_sd_columns(tmp_path, two_cities, sim_cache):
    d, root, osm = two_cities
    ref, _ = _build(tmp_path, "per_input", [root], sim_cache, '[sd]\nsource = "per-input"\n')
    table = f'[sd.sources]\nATX = "{osm / "texas.osm.pbf"}"\nPIT = "{osm / "pennsylvania.osm.pbf"}"\n'
    ds, m = _build(tmp_path, "table", [root], sim_cache, table, workers=2)
    a, b = _sd_rows(ref), _sd_rows(ds)
    assert a and set(a) <= set(b)
    assert all(a[k] == b[k] for k in a)
    assert m["sources"]["sd"]["sources"] == {
        "ATX": str(osm / "texas.osm.pbf"),
        "PIT": str(osm / "pennsylvania.osm.pbf"),
    }
    clips = sorted((sim_cache / "sd_clips").glob("*.osm.pbf"))
    assert {p.name[:3] for p in clips} >= {"ATX", "PIT"}
    # a folder of the two files: each city picks the file whose header box holds its frames
    ds2, _ = _build(tmp_path, "folder", [root], sim_cache, f'[sd]\nsource = "{osm}"\n')
    assert _sd_rows(ds2) == b


def test_frames_of_a_city_without_a_source_are_skipped_with_the_reason(tmp_path, two_cities, sim_cache):
    d, root, osm = two_cities
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    pipe.write_text(
        pipe.read_text().replace('[sd]\nsource = "per-input"\n', f'[sd.sources]\nATX = "{osm / "texas.osm.pbf"}"\n')
        + "max_skipped_fraction = 0.9\n"
    )
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", 1, "--no-preview")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "ds" / "manifest.json").read_text())
    reasons = [s for s in m["skipped"] if s["frame_id"]]
    assert reasons and all(
        "no SD source for city PIT" in s["reason"] and "[sd.sources]" in s["reason"] for s in reasons
    )
    assert {r["city"] for r in DatasetReader(tmp_path / "ds").iter_rows(columns=["city", "frame_id"])} == {"ATX"}


def test_worker_peak_rss_does_not_grow_with_the_state_file(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[ATX, 1])  # two tasks: they run in forked pool workers
    _build(tmp_path, "warm", [root], sim_cache, '[sd]\nsource = "per-input"\n')  # renders the imagery once, before both
    rss = {}
    for n in (20_000, 200_000):
        big = tmp_path / f"state-{n}.osm.pbf"
        write_synthetic_state(big, _real_roads([ATX, 1]), n, span_km=500)
        _, m = _build(tmp_path, f"b{n}", [root], sim_cache, f'[sd]\nsource = "{big}"\n', workers=2)
        rss[n] = m["build"]["worker_peak_rss_mb"]
        assert m["counts"]["frames"] == 22
    assert rss[20_000] > 0 and abs(rss[200_000] - rss[20_000]) / rss[20_000] < 0.2, rss
