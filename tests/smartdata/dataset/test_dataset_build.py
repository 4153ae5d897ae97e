"""``smart dataset build``: shards, manifest, resume after kill -9, faults, Ray, bad inputs."""

import json
import os
import signal
import subprocess
import sys
import time

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from smartdata.shards.reader import DatasetReader
from smartdata.shards.schema import CORE_COLUMNS
from smartdata.shards.writer import file_sha256
from smartdata.tiles.loopback_server import FaultConfig, TileServer
from smartdata.tiles.provider import open_tile_provider
from tests.conftest import copy_scenarios, smart, write_pipeline


@pytest.fixture(scope="session")
def scenarios(tmp_path_factory):
    return copy_scenarios(tmp_path_factory.mktemp("scen"))


@pytest.fixture(scope="session")
def reference(tmp_path_factory, scenarios, sim_cache):
    d = tmp_path_factory.mktemp("ref")
    pipe = write_pipeline(d / "p.toml", [scenarios], sim_cache)
    r = smart("dataset", "build", pipe, "--out", d / "ds", "--workers", "2")
    assert r.returncode == 0, r.stderr
    return d / "ds", pipe


def rows_of(folder, columns=None):
    return sorted(DatasetReader(folder).iter_rows(columns=columns), key=lambda r: r["frame_id"])


def test_shards_read_by_pyarrow_and_reader(reference):
    ds, _ = reference
    manifest = json.loads((ds / "manifest.json").read_text())
    assert manifest["schema_version"] == 1 and manifest["counts"]["frames"] == 8 * 11
    for s in manifest["shards"]:
        assert file_sha256(ds / s["path"]) == s["sha256"]
        assert pq.ParquetFile(ds / s["path"]).metadata.num_rows == s["rows"]
    table = pq.read_table(ds / "shards")
    assert set(CORE_COLUMNS) <= set(table.column_names) and table.num_rows == 88
    for col, k in (("sd_points", 2), ("lane_points", 3)):
        t = table.schema.field(col).type
        inner = t.value_type.value_type
        assert pa.types.is_list(t) and pa.types.is_list(t.value_type) and pa.types.is_fixed_size_list(inner)
        assert inner.list_size == k and inner.value_type == pa.float32()
    assert table.schema.field("lane_succ").type.value_type.value_type == pa.int32()
    rows = rows_of(ds)
    assert len({r["frame_id"] for r in rows}) == 88
    r = rows[5]
    img = cv2.imdecode(np.frombuffer(r["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (500, 250, 3)
    assert r["sat_source"].startswith("simulated:") and r["simulated"] is True
    assert all(len(p) == 11 for p in r["lane_points"]) and len(r["lane_succ"]) == len(r["lane_points"])
    assert len(r["sd_points"]) == len(r["sd_highway"]) == len(r["sd_lanes"]) == len(r["sd_oneway"])
    assert manifest["sources"]["imagery"]["simulated"] is True
    assert (ds / "preview.png").is_file()


def test_rerun_of_a_finished_dataset_is_up_to_date(reference, tmp_path):
    ds, pipe = reference
    shas = {p.name: file_sha256(p) for p in (ds / "shards").glob("*.parquet")}
    r = smart("dataset", "build", pipe, "--out", ds)
    assert r.returncode == 0 and "up to date" in r.stderr, r.stderr
    assert {p.name: file_sha256(p) for p in (ds / "shards").glob("*.parquet")} == shas
    other = tmp_path / "other.toml"
    other.write_text(pipe.read_text().replace("res_m_per_px = 0.2", "res_m_per_px = 0.2\njpeg_quality = 80"))
    r = smart("dataset", "build", other, "--out", ds)
    assert r.returncode == 2 and "--overwrite" in r.stderr


def test_kill_9_then_resume_gives_the_same_rows(tmp_path, reference, sim_cache, scenarios):
    ds_ref, pipe = reference
    out = tmp_path / "ds"
    proc = subprocess.Popen(
        [sys.executable, "-m", "smartmodel.cli", "dataset", "build", pipe, "--out", out, "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "_progress").glob("task-*.json"))) < 2:
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list((out / "_progress").glob("task-*.json")))
    assert 2 <= done < 8 and not (out / "manifest.json").exists()
    for shard in (out / "shards").glob("part-*.parquet"):  # whatever the kill left under a shard's name is complete
        assert pq.ParquetFile(shard).metadata.num_rows > 0
    r = smart("dataset", "build", pipe, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stderr
    assert rows_of(out) == rows_of(ds_ref)
    assert sorted(p.name for p in (out / "shards").glob("*.parquet")) == sorted(
        p.name for p in (ds_ref / "shards").glob("*.parquet")
    )


def test_faulty_tile_server_gives_byte_identical_imagery(tmp_path, reference, sim_cache, scenarios):
    ds_ref, _ = reference
    # the session cache holds one ATX imagery folder per set of scenarios other tests built; the reference build's
    # covers every ATX scenario of the sample (the most HD maps), whatever order the tests ran in
    atx = max(
        sim_cache.glob("sim_imagery/ATX-*"),
        key=lambda f: (len(json.loads((f / "imagery.json").read_text())["hd_maps"]), f.name),
    )
    folder_provider = open_tile_provider(str(atx))
    atx_root = tmp_path / "atx"
    atx_root.mkdir()
    for s in sorted(scenarios.iterdir()):  # the ATX scenarios of the SD++ sample
        city = pq.read_table(next(s.glob("scenario_*.parquet")), columns=["city"]).column("city")[0].as_py()
        if city == "austin":
            (atx_root / s.name).symlink_to(s, target_is_directory=True)
    results = {}
    for name, faults in (
        ("clean", FaultConfig()),
        ("faulty", FaultConfig(fail_rate=0.2, rate_429=0.1, truncate_rate=0.1, html_rate=0.1, seed=3)),
    ):
        with TileServer(folder_provider, "jpg", faults=faults) as srv:
            roots = [atx_root / s for s in sorted(os.listdir(atx_root))]
            pipe = write_pipeline(
                tmp_path / f"{name}.toml", roots, tmp_path / f"cache-{name}", imagery=srv.url_template
            )
            # fault-tolerant fetching: more attempts, short waits
            text = pipe.read_text().replace(
                "res_m_per_px = 0.2", "res_m_per_px = 0.2\nmax_attempts = 30\nretry_base_delay_s = 0.005"
            )
            pipe.write_text(text)
            r = smart("dataset", "build", pipe, "--out", tmp_path / name, "--workers", "2")
            assert r.returncode == 0, r.stderr
            if name == "faulty":
                assert srv.log.outcomes["500"] > 0 and srv.log.outcomes["truncate"] > 0
        results[name] = {r["frame_id"]: r["sat_jpeg"] for r in rows_of(tmp_path / name, ["frame_id", "sat_jpeg"])}
    assert results["clean"] and results["clean"] == results["faulty"]
    ref = {r["frame_id"]: r["sat_jpeg"] for r in rows_of(ds_ref, ["frame_id", "sat_jpeg"])}
    assert all(ref[k] == v for k, v in results["clean"].items())  # the same crops as straight from the folder


def test_bad_inputs_are_skipped_and_listed(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[5, 7])
    bad, nomap = sorted(root.iterdir())
    p = next(bad.glob("scenario_*.parquet"))
    p.write_bytes(p.read_bytes()[:2000])
    next(nomap.glob("log_map_archive_*.json")).unlink()
    good = copy_scenarios(tmp_path / "in2", which=[6])
    pipe = write_pipeline(tmp_path / "p.toml", [root, good], sim_cache)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "ds" / "manifest.json").read_text())
    reasons = " | ".join(s["reason"] for s in m["skipped"])
    assert m["counts"]["inputs_skipped"] == 2 and "malformed parquet" in reasons and "map" in reasons
    assert m["counts"]["frames"] == 11
    assert "skipped" in r.stderr
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds2", "--strict")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()[-1]) > 0 and "Traceback" not in r.stderr


def test_frame_outside_osm_extract_is_skipped(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[5])
    scen = next(root.iterdir())
    osm = next(scen.glob("*.osm"))
    import re

    from smartdata.av2.frames import SamplingConfig, sample_frames
    from smartdata.av2.inputs import discover_inputs

    text = osm.read_text()
    # cut the extract at the ego's mean latitude: the northern half of every footprint leaves it (and the ways
    # lose the coordinates they carry on their <nd> elements, which would otherwise stand in for the cut nodes)
    cut = float(np.mean([f.lat_deg for f in sample_frames(discover_inputs(scen)[0], SamplingConfig(1.0))]))
    text = re.sub(r'(<nd ref="[0-9]+") lat="[-0-9.]+" lon="[-0-9.]+"', r"\1", text)
    lines = [
        l
        for l in text.splitlines()
        if not (
            l.strip().startswith("<node")
            and l.strip().endswith("/>")
            and float(re.search(r'lat="([-0-9.]+)"', l).group(1)) > cut
        )
    ]
    (scen / osm.name).write_text("\n".join(lines))
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", "1")
    assert r.returncode == 1 and "outside the OSM extract" in r.stderr, r.stderr  # every frame skipped: the build fails
    m = json.loads((tmp_path / "ds" / "manifest.json").read_text())
    assert m["counts"]["frames_skipped"] > 0
    assert any("outside the OSM extract" in s["reason"] for s in m["skipped"])


def test_ray_gives_the_same_rows_as_the_process_pool(tmp_path, reference):
    pytest.importorskip("ray")
    ds_ref, pipe = reference
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ray", "--executor", "ray", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert rows_of(tmp_path / "ray") == rows_of(ds_ref)
