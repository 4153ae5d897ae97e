"""Idempotent reruns, appended inputs, --overwrite that deletes only ours, builds that fail on skips."""

import json

from smartdata.shards.writer import file_sha256
from tests.conftest import copy_scenarios, smart, write_pipeline


def _state(ds):
    return {
        p.relative_to(ds).as_posix(): (file_sha256(p), p.stat().st_mtime_ns)
        for p in sorted(ds.rglob("*"))
        if p.is_file()
    }


def test_rerun_is_up_to_date_and_appending_builds_only_new_tasks(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[1, 5])
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    out = tmp_path / "ds"
    r = smart("dataset", "build", pipe, "--out", out, "--workers", 1)
    assert r.returncode == 0, r.stderr
    before = _state(out)
    r = smart("dataset", "build", pipe, "--out", out, "--workers", 1)
    assert r.returncode == 0 and "up to date" in r.stderr, r.stderr
    assert _state(out) == before  # nothing rewritten, not even touched
    # a different pipeline still needs --overwrite
    other = tmp_path / "other.toml"
    other.write_text(pipe.read_text().replace("rate_hz = 1.0", "rate_hz = 0.5"))
    r = smart("dataset", "build", other, "--out", out)
    assert r.returncode == 2 and "--overwrite" in r.stderr
    # add a scenario (and a root): only its task runs, the earlier shards stay as they were
    more = copy_scenarios(tmp_path / "more", which=[6])
    pipe2 = write_pipeline(tmp_path / "p2.toml", [root, more], sim_cache)
    r = smart("dataset", "build", pipe2, "--out", out, "--workers", 1, "--no-preview")
    assert r.returncode == 0, r.stderr
    assert "appending: 2 of 3 tasks already done" in r.stderr
    after = _state(out)
    for name in ("shards/part-00000.parquet", "shards/part-00001.parquet"):
        assert after[name] == before[name]
    m = json.loads((out / "manifest.json").read_text())
    assert m["counts"]["frames"] == 33 and [s["path"] for s in m["shards"]][-1] == "shards/part-00002.parquet"
    assert m["counts"]["inputs"] == 3
    # removing an input needs --overwrite
    r = smart("dataset", "build", pipe, "--out", out)
    assert r.returncode == 2 and "no longer under [inputs]" in r.stderr


def test_overwrite_deletes_only_what_the_build_wrote(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[5])
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    out = tmp_path / "ds"
    assert smart("dataset", "build", pipe, "--out", out, "--workers", 1).returncode == 0
    (out / "notes.txt").write_text("my notes")
    (out / "shards" / "stale.parquet").write_bytes(b"x")
    r = smart("dataset", "build", pipe, "--out", out, "--workers", 1, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "notes.txt").read_text() == "my notes"
    assert not (out / "shards" / "stale.parquet").exists() and (out / "manifest.json").is_file()


def test_build_with_too_many_skipped_frames_exits_1_with_the_reasons(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[5])
    scen = next(root.iterdir())
    next(scen.glob("*.osm")).unlink()
    (scen / "roads.osm").write_text('<?xml version="1.0"?><osm version="0.6"></osm>')  # an extract with no roads
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", 1, "--no-preview")
    assert r.returncode == 1, r.stderr
    assert "0 frames" in r.stderr and "outside the OSM extract" in r.stderr


def test_unknown_keys_and_non_boolean_flags_are_errors(tmp_path, sim_cache):
    pipe = write_pipeline(tmp_path / "p.toml", [tmp_path], sim_cache)
    bad = tmp_path / "bad.toml"
    bad.write_text(pipe.read_text().replace("rate_hz = 1.0", "rate_hz = 1.0\nrate_hx = 2"))
    r = smart("dataset", "plan", bad)
    assert r.returncode == 2 and "rate_hx" in r.stderr and "rate_hz" in r.stderr
    bad.write_text(pipe.read_text() + '\n[lane_graph]\ninclude_bike = "no"\n')
    r = smart("dataset", "plan", bad)
    assert r.returncode == 2 and "TOML boolean" in r.stderr
    bad.write_text(pipe.read_text().replace("zoom = 20", "zoom = 30"))
    r = smart("dataset", "plan", bad)
    assert r.returncode == 2 and "zoom" in r.stderr
