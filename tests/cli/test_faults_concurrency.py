"""Writers that share: two builds started together on one fresh cache (simulated imagery, SD clips), many
processes filling one tile cache, and the locks that keep a second build or trainer out of a folder in use."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smartdata.errors import FolderBusyError
from smartdata.folder_lock import FolderLock, read_owner
from tests.conftest import copy_scenarios, smart, write_pipeline
from tests.faults_support import start_smart


def _digests(ds: Path) -> list[str]:
    return sorted(s["sha256"] for s in json.loads((ds / "manifest.json").read_text())["shards"])


def test_two_builds_started_together_on_one_fresh_cache_give_the_rows_of_a_build_alone(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[3])
    osm = next(next(root.iterdir()).glob("*.osm"))
    extra_sd = f'source = "{osm}"'  # one OSM file for the city: clipped once into <cache>/sd_clips

    def pipeline(name: str, cache: Path) -> Path:
        p = write_pipeline(tmp_path / f"{name}.toml", [root], cache)
        p.write_text(p.read_text().replace('source = "per-input"', extra_sd))
        return p

    shared = tmp_path / "shared_cache"
    procs = [
        start_smart(["dataset", "build", pipeline("shared", shared), "--out", tmp_path / f"ds{k}", "--workers", "1"])
        for k in (1, 2)
    ]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (_, err) in zip(procs, results):
        assert p.returncode == 0, err[-2000:]
    r = smart("dataset", "build", pipeline("alone", tmp_path / "alone_cache"), "--out", tmp_path / "alone")
    assert r.returncode == 0, r.stderr[-2000:]
    assert _digests(tmp_path / "ds1") == _digests(tmp_path / "ds2") == _digests(tmp_path / "alone")
    assert [p.name for p in shared.rglob(".tmp-*")] == []  # no partial file or folder in the cache
    folders = [p for p in (shared / "sim_imagery").iterdir() if p.is_dir()]
    assert len(folders) == 1 and (folders[0] / "imagery.json").is_file()
    assert len(list((shared / "sd_clips").glob("*.osm.pbf"))) == 1


def _fill_cache(root: str, seed: int, q) -> None:
    from smartdata.tiles.cache import TileCache
    from smartdata.tiles.tile_math import TileId

    cache = TileCache(root, "shared", "png")
    bad = 0
    for i in range(300):
        t = TileId(20, (i * 7 + seed) % 40, 5)
        data = cache.get(t)
        if data is not None and data != _tile_bytes(t):
            bad += 1
        cache.put(t, _tile_bytes(t))
    q.put((bad, cache.stats.corrupt_dropped))


def _tile_bytes(t) -> bytes:
    import cv2
    import numpy as np

    img = np.full((256, 256, 3), (t.x * 5) % 255, np.uint8)
    return cv2.imencode(".png", img)[1].tobytes()


def test_processes_filling_one_tile_cache_never_read_a_partial_tile(tmp_path):
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    procs = [ctx.Process(target=_fill_cache, args=(str(tmp_path), s, q)) for s in range(4)]
    for p in procs:
        p.start()
    outcomes = [q.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    assert outcomes == [(0, 0)] * 4  # every tile read was complete and the one written
    assert list(tmp_path.rglob(".tmp-*")) == [] and len(list(tmp_path.rglob("*.png"))) == 40


HOLD = """
import sys, time
from smartdata.folder_lock import FolderLock
FolderLock(sys.argv[1], sys.argv[2], "a holder").acquire()
print("held", flush=True)
time.sleep(120)
"""


def _hold(folder: Path, name: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder), name], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_lock_is_refused_while_its_owner_lives_and_taken_over_once_it_is_killed(tmp_path):
    holder = _hold(tmp_path / "f", "x.lock")
    try:
        with pytest.raises(FolderBusyError, match=rf"pid {holder.pid} on "):
            FolderLock(tmp_path / "f", "x.lock", "a test").acquire()
        owner = read_owner(tmp_path / "f" / "x.lock")
        assert owner.pid == holder.pid and owner.host
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    assert (tmp_path / "f" / "x.lock").exists()  # a stale lock file: its owner is gone
    with FolderLock(tmp_path / "f", "x.lock", "a test") as lock:
        assert lock.held and read_owner(lock.path).pid == os.getpid()
    assert not (tmp_path / "f" / "x.lock").exists()


def test_a_second_trainer_is_refused_before_it_touches_the_run_folder(tmp_path):
    from smartmodel.train.run import TrainConfig, train
    from smartmodel.train.run_lock import LOCK, RunFolderBusyError

    run = tmp_path / "run"
    run.mkdir()
    (run / "last.pt").write_bytes(b"the first trainer's checkpoint")
    holder = _hold(run, LOCK)
    try:
        with pytest.raises(RunFolderBusyError, match="a training run is already writing here"):
            train(TrainConfig(), tmp_path / "no_data", run, overwrite=True)
        assert (run / "last.pt").read_bytes() == b"the first trainer's checkpoint"  # --overwrite deleted nothing
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()


def test_a_second_build_into_one_output_folder_is_refused(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[1])
    pipe = write_pipeline(tmp_path / "p.toml", [root], sim_cache)
    holder = _hold(tmp_path / "ds", ".smart-build.lock")
    try:
        t0 = time.time()
        r = smart("dataset", "build", pipe, "--out", tmp_path / "ds", "--workers", "1")
        assert r.returncode == 2 and "another dataset build is already writing here" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and time.time() - t0 < 60
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    assert not (tmp_path / "ds" / "shards").exists()
