"""Object storage end to end, against a real S3 API on loopback (moto's server on 127.0.0.1): a build whose inputs
are scenarios in a bucket and whose shards and manifest go to a bucket gives the rows (and the shard bytes) of the
local build; kill -9 and a rerun resume it; split, info, train and predict read the bucket; a Ray build's workers
read from and write to it; the fake secret key never reaches a log line, an object, an error or the cache."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tests.conftest import copy_scenarios, smart, write_pipeline
from tests.faults_support import start_smart, wait_for
from tests.object_store import FAKE_SECRET_KEY, S3Server

SCENARIOS = [0, 2, 5]
TINY_TOML = """[model]
config = "smart_tiny"
[model.overrides]
image_h = 64
image_w = 32
[train]
batch_size = 2
max_steps = 2
warmup_steps = 1
log_every = 1
ckpt_every = 2
val_every = 0
"""


@pytest.fixture(scope="module")
def s3():
    server = S3Server()
    for b in ("inputs", "out"):
        server.bucket(b)
    yield server
    server.stop()


@pytest.fixture(scope="module")
def world(tmp_path_factory, s3, sim_cache):
    """Three real scenarios on disk and in ``s3://inputs/av2/train``, and their local build (the reference)."""
    d = tmp_path_factory.mktemp("objstore")
    root = copy_scenarios(d / "in", which=SCENARIOS)
    s3.upload(root, "s3://inputs/av2/train")
    local = write_pipeline(d / "local.toml", [root], sim_cache)
    r = smart("dataset", "build", local, "--out", d / "local", "--workers", "2", "--no-preview")
    assert r.returncode == 0, r.stderr
    remote = write_pipeline(d / "remote.toml", ["s3://inputs/av2/train"], sim_cache)
    return {"dir": d, "local": d / "local", "remote_pipe": remote, "cache": sim_cache}


@pytest.fixture(scope="module")
def bucket_ds(world, s3):
    """The same build from the bucket into ``s3://out/ds``, split there; the logs of both commands."""
    env = s3.env()
    r = smart("dataset", "build", world["remote_pipe"], "--out", "s3://out/ds", "--workers", "2", env=env)
    assert r.returncode == 0, r.stderr
    s = smart("dataset", "split", "s3://out/ds", "--geo-disjoint", "--cell-m", "500", "--val", "0.3", env=env)
    assert s.returncode == 0, s.stderr
    return {"uri": "s3://out/ds", "logs": r.stdout + r.stderr + s.stdout + s.stderr}


def _manifest(s3, uri):
    return json.loads(s3.read(f"{uri}/manifest.json"))


def _digests(manifest):
    return [(s["path"], s["sha256"]) for s in manifest["shards"]]


def _rows(s3, uri):
    m = _manifest(s3, uri)
    tables = [pq.read_table(pa.BufferReader(s3.read(f"{uri}/{s['path']}"))) for s in m["shards"]]
    return sorted((r for t in tables for r in t.to_pylist()), key=lambda r: r["frame_id"])


def _local_rows(ds: Path):
    m = json.loads((ds / "manifest.json").read_text())
    return sorted(
        (r for s in m["shards"] for r in pq.read_table(ds / s["path"]).to_pylist()), key=lambda r: r["frame_id"]
    )


def test_a_build_from_a_bucket_into_a_bucket_gives_the_rows_of_the_local_build(world, bucket_ds, s3):
    local = json.loads((world["local"] / "manifest.json").read_text())
    remote = _manifest(s3, bucket_ds["uri"])
    assert _digests(remote) == _digests(local)  # the same Parquet bytes, shard by shard
    assert _rows(s3, bucket_ds["uri"]) == _local_rows(world["local"])
    assert remote["counts"] == local["counts"] and remote["pipeline"]["roots"] == ["s3://inputs/av2/train"]
    keys = s3.keys(bucket_ds["uri"])
    assert {"manifest.json", "splits.json", "preview.png", "_progress/plan.json"} <= set(keys)
    assert not [k for k in keys if ".tmp-" in k or k.endswith(".lock")]
    r = smart("dataset", "split", world["local"], "--geo-disjoint", "--cell-m", "500", "--val", "0.3")
    assert r.returncode == 0, r.stderr
    assert json.loads(s3.read(f"{bucket_ds['uri']}/splits.json")) == json.loads(
        (world["local"] / "splits.json").read_text()
    )
    r = smart("dataset", "info", bucket_ds["uri"], "--json", env=s3.env())
    assert r.returncode == 0 and json.loads(r.stdout)["counts"] == local["counts"], r.stderr
    r = smart("dataset", "build", world["remote_pipe"], "--out", bucket_ds["uri"], env=s3.env())
    assert r.returncode == 0 and "up to date" in r.stderr, r.stderr


def test_the_secret_key_never_reaches_logs_objects_errors_or_the_cache(world, bucket_ds, s3):
    assert FAKE_SECRET_KEY not in bucket_ds["logs"]
    for key in s3.keys(bucket_ds["uri"]):
        assert FAKE_SECRET_KEY.encode() not in s3.read(f"{bucket_ds['uri']}/{key}"), key
    for p in Path(world["cache"]).rglob("*"):
        assert FAKE_SECRET_KEY not in str(p)
        assert not p.is_file() or FAKE_SECRET_KEY.encode() not in p.read_bytes(), p
    for argv in (
        ["dataset", "info", "s3://no-such-bucket/ds"],
        ["dataset", "build", world["remote_pipe"], "--out", "s3://no-such-bucket/ds"],
    ):
        r = smart(*argv, env=s3.env())
        assert r.returncode == 2 and "s3://no-such-bucket/ds" in r.stderr, r.stderr
        assert FAKE_SECRET_KEY not in r.stderr + r.stdout and "Traceback" not in r.stderr
    bad = world["dir"] / "bad.toml"
    bad.write_text(world["remote_pipe"].read_text().replace("s3://inputs/av2/train", "s3://inputs/nothing/here"))
    r = smart("dataset", "build", bad, "--out", "s3://out/bad", env=s3.env())
    assert r.returncode == 2 and "s3://inputs/nothing/here: input root not found" in r.stderr, r.stderr


def test_kill_9_mid_build_in_a_bucket_then_a_rerun_gives_the_shards_of_a_clean_build(world, s3):
    out = "s3://out/killed"
    argv = ["dataset", "build", world["remote_pipe"], "--out", out, "--workers", "1", "--no-preview"]
    for done in (1, 2):  # killed once the first task is recorded, then (resumed) once the second is
        proc = start_smart(argv, env=s3.env())
        wait_for(proc, lambda: sum(k.startswith("_progress/task-") for k in s3.keys(out)) >= done)
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=120)
        assert "manifest.json" not in s3.keys(out)  # the commit point is written last
    time.sleep(0.5)  # orphaned pool workers of a killed build notice their parent is gone
    r = smart(*argv, env=s3.env())
    assert r.returncode == 0, r.stderr[-2000:]
    local = json.loads((world["local"] / "manifest.json").read_text())
    assert _digests(_manifest(s3, out)) == _digests(local)
    assert not [k for k in s3.keys(out) if ".tmp-" in k or k.endswith(".lock")]


def test_ray_workers_read_from_and_write_to_the_bucket(world, s3):
    pytest.importorskip("ray")
    out = "s3://out/ray"
    r = smart(
        "dataset", "build", world["remote_pipe"], "--out", out, "--executor", "ray", "--workers", "2", "--no-preview",
        env=s3.env(),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    local = json.loads((world["local"] / "manifest.json").read_text())
    assert _digests(_manifest(s3, out)) == _digests(local)
    assert _manifest(s3, out)["build"]["executor"] == "ray"


def test_train_and_predict_read_the_dataset_from_the_bucket(world, bucket_ds, s3, tmp_path):
    env = s3.env()
    pipe = tmp_path / "t.toml"
    pipe.write_text(TINY_TOML)
    r = smart("train", pipe, "--data", bucket_ds["uri"], "--out", tmp_path / "run", "--workers", "1", env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    steps = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [x["step"] for x in steps if "loss" in x] == [1, 2]
    (world["local"] / "splits.json").write_bytes(s3.read(f"{bucket_ds['uri']}/splits.json"))
    preds = {}
    for name, data, workers in (("bucket", bucket_ds["uri"], "1"), ("local", world["local"], "0")):
        out = tmp_path / f"{name}.json"
        r = smart(
            "predict", tmp_path / "run", "--data", data, "--split", "val", "--out", out, "--workers", workers, env=env
        )
        assert r.returncode == 0, r.stderr[-2000:]
        preds[name] = json.loads(out.read_text())
    assert preds["bucket"] == preds["local"] and preds["local"]
    assert FAKE_SECRET_KEY not in r.stderr + (tmp_path / "run" / "metrics.jsonl").read_text()
