"""The storage layer against a real S3 API on loopback (moto's server): URIs, path-like objects, atomic
publication, anonymous reads of a public bucket, lazy AV2 listing, locks, and errors that name the URI and never
the secret key."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from smartdata.av2.object_inputs import discover_object_inputs
from smartdata.errors import ConfigError, FolderBusyError, StorageError
from smartdata.shards.writer import write_shard
from smartdata.storage.location import as_location, local_copy, open_parquet
from smartdata.storage.object_lock import ObjectLock
from smartdata.storage.object_path import ObjectPath
from smartdata.storage.object_writes import publish_object, remove_stale_temps, write_json
from smartdata.storage.uri import StorageURI, parse_uri
from tests.conftest import sdpp_scenarios
from tests.object_store import FAKE_SECRET_KEY, S3Server


@pytest.fixture(scope="module")
def s3():
    server = S3Server()
    server.bucket("data")
    server.bucket("public", public=True)
    yield server
    server.stop()


@pytest.fixture
def env(s3, monkeypatch):
    for k, v in s3.env().items():
        if k.startswith("AWS_"):
            monkeypatch.setenv(k, v)
    monkeypatch.delenv("AWS_NO_SIGN_REQUEST", raising=False)
    return s3


def test_uris_parse_join_and_refuse_credentials():
    u = parse_uri("s3://argoverse/datasets/av2//motion-forecasting/train/?anonymous=true")
    assert u == StorageURI("s3", "argoverse", "datasets/av2/motion-forecasting/train", anonymous=True)
    assert str(u.child("0a1e", "scenario_0a1e.parquet")).endswith("train/0a1e/scenario_0a1e.parquet?anonymous=true")
    assert parse_uri("gcs://b/k").scheme == "gs" and parse_uri("s3://b").fs_path == "b"
    assert str(ObjectPath.parse("s3://b/x/shards/part-00001.parquet").parent) == "s3://b/x/shards"
    assert ObjectPath.parse("s3://b/a.tar.gz").suffix == ".gz" and ObjectPath.parse("s3://b/a.json").stem == "a"
    assert isinstance(as_location("out/ds"), Path) and isinstance(as_location("s3://b/ds"), ObjectPath)
    for bad, said in (
        ("s3://b/k?secret_access_key=abc", "credentials"),
        ("s3://AKIA:abc@b/k", "credentials"),
        ("s3:///k", "no bucket"),
        ("s3://b/k?anonymous=maybe", "true or false"),
    ):
        with pytest.raises(ConfigError, match=said) as e:
            parse_uri(bad, "[inputs] roots")
        assert "abc" not in str(e.value) and "[inputs] roots" in str(e.value)


def test_object_paths_read_write_list_and_publish_atomically(env):
    root = ObjectPath.parse("s3://data/t1")
    write_json(root / "_progress" / "task-00000.json", {"task_id": 0})
    publish_object(root / "shards" / "a.bin", b"x" * 1000)
    assert json.loads((root / "_progress" / "task-00000.json").read_text()) == {"task_id": 0}
    assert root.is_dir() and (root / "shards" / "a.bin").is_file() and not (root / "nope").exists()
    assert [p.name for p in root.iterdir()] == ["_progress", "shards"]
    assert env.keys("s3://data/t1") == ["_progress/task-00000.json", "shards/a.bin"]  # no temporary left
    assert (root / "shards" / "a.bin").stat().st_size == 1000
    # a temporary of a dead process of this host (a build killed mid-upload) is removed; a live one stays
    dead, live = f".tmp-b.bin.{_host()}.999999.ab12", f".tmp-c.bin.{_host()}.{os.getpid()}.cd34"
    for name in (dead, live):
        (root / "shards" / name).fs.open_output_stream(f"data/t1/shards/{name}").close()
    assert remove_stale_temps(root / "shards") == 1
    assert sorted(p.name for p in (root / "shards").iterdir()) == [live, "a.bin"]


def _host() -> str:
    from smartdata.atomic import temp_tag

    return temp_tag().split(".")[0]


def test_shards_in_a_store_are_the_bytes_of_a_local_shard(env, tmp_path):
    rows = [
        {"frame_id": f"f{i}", "scenario_id": "s", "city": "ATX", "timestamp_ns": i, "sat_jpeg": b"\xff" * i}
        for i in range(20)
    ]
    local = write_shard(tmp_path / "part.parquet", rows, row_group_rows=8)
    remote = write_shard(ObjectPath.parse("s3://data/t2/part.parquet"), rows, row_group_rows=8)
    assert remote == local
    assert env.read("s3://data/t2/part.parquet") == (tmp_path / "part.parquet").read_bytes()
    pf = open_parquet(ObjectPath.parse("s3://data/t2/part.parquet"))
    assert (
        pf.num_row_groups == 3
        and pf.read_row_group(2).to_pylist() == pq.read_table(tmp_path / "part.parquet").slice(16).to_pylist()
    )


def test_public_bucket_reads_anonymously_and_errors_name_the_uri_not_the_secret(env, tmp_path, monkeypatch):
    src = tmp_path / "pub"
    (src / "x").mkdir(parents=True)
    (src / "x" / "a.osm").write_bytes(b"<osm/>")
    env.upload(src, "s3://public/p", public=True)
    monkeypatch.delenv("AWS_ACCESS_KEY_ID")
    monkeypatch.delenv("AWS_SECRET_ACCESS_KEY")
    obj = ObjectPath.parse("s3://public/p/x/a.osm?anonymous=true")
    assert obj.read_bytes() == b"<osm/>"
    copy = local_copy(obj, tmp_path / "cache")
    assert copy.read_bytes() == b"<osm/>" and copy.name == "a.osm" and copy.parent.parent.name == "objects"
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", FAKE_SECRET_KEY)
    with pytest.raises(StorageError) as e:
        ObjectPath.parse("s3://no-such-bucket/ds/manifest.json").read_text()
    msg = str(e.value)
    assert msg.startswith("s3://no-such-bucket/ds/manifest.json: cannot read it") and "AWS_ENDPOINT_URL" in msg
    assert FAKE_SECRET_KEY not in msg


def test_av2_roots_are_listed_by_level_without_looking_into_scenario_folders(env, tmp_path):
    scen = sdpp_scenarios()[:2]
    for s in scen:
        (tmp_path / "mf" / "train" / s.name).mkdir(parents=True)
        for f in s.iterdir():
            if f.suffix in (".parquet", ".json"):
                (tmp_path / "mf" / "train" / s.name / f.name).write_bytes(f.read_bytes())
    (tmp_path / "mf" / "val" / "broken").mkdir(parents=True)
    (tmp_path / "mf" / "val" / "broken" / "scenario_x.parquet").write_bytes(b"")
    env.upload(tmp_path / "mf", "s3://data/mf")
    errors: list = []
    found = list(discover_object_inputs(ObjectPath.parse("s3://data/mf"), errors))
    assert [i.input_id for i in found] == [s.name for s in scen]
    assert found[0].data_path == ObjectPath.parse(f"s3://data/mf/train/{scen[0].name}/scenario_{scen[0].name}.parquet")
    assert found[0].map_path.is_file()
    assert errors == [
        (
            "s3://data/mf/val/broken",
            "s3://data/mf/val/broken: 0 map files; expected one scenario_*.parquet and one log_map_archive_*.json",
        )
    ]
    one = list(discover_object_inputs(ObjectPath.parse(f"s3://data/mf/train/{scen[1].name}")))
    assert [i.input_id for i in one] == [scen[1].name]


def test_one_build_per_dataset_in_a_store(env):
    folder = ObjectPath.parse("s3://data/locked")
    with ObjectLock(folder, ".smart-build.lock", "another dataset build"):
        assert (folder / ".smart-build.lock").is_file()
        other = ObjectLock(folder, ".smart-build.lock", "another dataset build")
        other._me = None
        # a live owner on this host (a process of ours other than this one) refuses
        owner = json.loads((folder / ".smart-build.lock").read_text())
        write_json(folder / ".smart-build.lock", {**owner, "pid": os.getppid()})
        with pytest.raises(FolderBusyError, match="delete s3://data/locked/.smart-build.lock"):
            other.acquire()
        write_json(folder / ".smart-build.lock", {**owner, "pid": 999999})  # a dead owner: taken over
        other.acquire()
        other.release()
    assert not (folder / ".smart-build.lock").exists()
