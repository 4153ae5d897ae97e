"""Every writer on a full disk (ENOSPC) or past a file-size limit (EFBIG, ``ulimit -f``): one error naming the
file, no temporary left, the earlier file of that name intact. Files that are not checkpoints: one error each.
A trainer killed (kill -9) in the middle of a checkpoint write leaves the previous checkpoint loadable."""

from __future__ import annotations

import errno
import json
import os
import pickle
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from smartdata.atomic import atomic_write_json, remove_stale_temps
from smartdata.errors import OutputWriteError
from tests.conftest import OSM
from tests.faults_support import files_limited_to

SAVE_TINY = """
import torch
from smartmodel.train.checkpoint import save_checkpoint
from smartmodel.config import get_config
from smartmodel.train.train_config import TrainConfig


def save_tiny(path, step):
    model = torch.nn.Linear(64, 64)
    opt = torch.optim.SGD(model.parameters(), lr=0.1)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 1.0)
    scaler = torch.amp.GradScaler("cpu", enabled=False)
    mcfg, tcfg = get_config("smart_tiny"), TrainConfig()
    save_checkpoint(path, model=model, opt=opt, sched=sched, scaler=scaler, step=step, mcfg=mcfg, tcfg=tcfg)
"""


def _save_tiny(path: Path, step: int) -> None:
    scope: dict = {}
    exec(SAVE_TINY, scope)
    scope["save_tiny"](path, step)


def _temps(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".tmp-*"))


def _write_shard(path: Path) -> None:
    from smartdata.shards.writer import write_shard

    write_shard(path, [], 8)


def _write_tile(path: Path) -> None:
    from smartdata.tiles.cache import TileCache
    from smartdata.tiles.tile_math import TileId

    cache = TileCache(path.parents[4], "src", "png")  # <root>/tiles/src/20/1/2.png
    cache.put(TileId(20, 1, 2), b"\x89PNG" + bytes(4000))


def _write_clip(path: Path) -> None:
    from smartdata.sd.clip import clip_osm_file
    from smartdata.sd.footprint_cells import FootprintCells

    cells = FootprintCells.from_points(np.array([30.2672]), np.array([-97.7431]), 2000.0)
    clip_osm_file(OSM / "austin_downtown_osmapi_map.osm.pbf", cells, None, path)


def _write_predictions(path: Path) -> None:
    from smartdata.json_map_writer import JsonMapWriter

    with JsonMapWriter(path) as w:
        for k in range(200):
            w.write(f"frame_{k:03d}", {"lane_centerline": [{"id": 0, "points": [[0.0, 0.0, 0.0]] * 11}]})


WRITERS = {
    "manifest": ("ds/manifest.json", lambda p: atomic_write_json(p, {"shards": ["x" * 64] * 200})),
    "shard": ("ds/shards/part-00000.parquet", _write_shard),
    "tile": ("cache/tiles/src/20/1/2.png", _write_tile),
    "clip": ("cache/sd_clips/ATX-0.osm.pbf", _write_clip),
    "checkpoint": ("run/last.pt", lambda p: _save_tiny(p, 7)),
    "prediction": ("pred.json", _write_predictions),
}


@pytest.mark.parametrize("name", sorted(WRITERS))
def test_a_write_past_the_file_size_limit_names_the_file_and_keeps_the_earlier_one(tmp_path, name):
    rel, write = WRITERS[name]
    target = tmp_path / rel
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(b"earlier")
    with files_limited_to(256), pytest.raises(OutputWriteError) as info:
        write(target)
    msg = str(info.value)
    assert str(target) in msg and ("file too large" in msg or "write failed" in msg), msg
    assert target.read_bytes() == b"earlier" and _temps(tmp_path) == []


@pytest.mark.parametrize("name", ["manifest", "shard", "prediction"])
def test_no_space_left_on_the_device_names_the_file(tmp_path, monkeypatch, name):
    rel, write = WRITERS[name]
    target = tmp_path / rel
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(b"earlier")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)  # where a network filesystem reports a full disk
    with pytest.raises(OutputWriteError, match="no space left on the device") as info:
        write(target)
    assert str(target) in str(info.value) and target.read_bytes() == b"earlier" and _temps(tmp_path) == []


def _not_checkpoints(d: Path) -> dict[str, Path]:
    files = {"text": b"hello", "empty": b"", "html": b"<html><body>502 Bad Gateway</body></html>"}
    out = {}
    for name, data in files.items():
        (d / f"{name}.pt").write_bytes(data)
        out[name] = d / f"{name}.pt"
    with zipfile.ZipFile(d / "zip.pt", "w") as zf:
        zf.writestr("notes/readme.txt", "a zip, not a checkpoint")
    (d / "pickle.pt").write_bytes(pickle.dumps(Path("/etc")))  # a pickle of an object, not of data
    (d / "pickle_dict.pt").write_bytes(pickle.dumps({"model": 1}))
    torch.save([1, 2, 3], d / "list.pt")
    torch.save({"model": "weights?", "model_config": {}, "step": 1}, d / "strings.pt")
    _save_tiny(d / "good.pt", 3)
    whole = (d / "good.pt").read_bytes()
    for cut in (10, len(whole) // 2, len(whole) - 30):
        (d / f"truncated_{cut}.pt").write_bytes(whole[:cut])
    return {p.stem: p for p in d.glob("*.pt") if p.name != "good.pt"}


def test_files_that_are_not_checkpoints_give_one_line_each(tmp_path):
    from smartmodel.errors import DataError
    from smartmodel.train.checkpoint import load_checkpoint

    files = _not_checkpoints(tmp_path)
    assert len(files) >= 10
    for name, path in sorted(files.items()):
        with pytest.raises(DataError) as info:
            load_checkpoint(path)
        msg = str(info.value)
        assert msg.startswith(f"{path}: ") and "not a smart checkpoint" in msg and "\n" not in msg, (name, msg)
    assert load_checkpoint(tmp_path / "good.pt")["step"] == 3


KILL_MID_WRITE = (
    SAVE_TINY
    + """
import io, sys, time
from pathlib import Path

path, marker = Path(sys.argv[1]), Path(sys.argv[2])
save_tiny(path, 1)
real_save = torch.save


def half_then_hang(obj, f):  # the second checkpoint: half of its bytes reach the temporary, then kill -9
    buf = io.BytesIO()
    real_save(obj, buf)
    with open(f, "wb") as fh:
        fh.write(buf.getvalue()[: len(buf.getvalue()) // 2])
    marker.write_text("mid-write")
    time.sleep(120)


torch.save = half_then_hang
save_tiny(path, 2)
"""
)


def test_kill_9_during_a_checkpoint_write_leaves_the_previous_one_loadable(tmp_path):
    from smartmodel.train.checkpoint import load_checkpoint

    run, marker = tmp_path / "run", tmp_path / "marker"
    run.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", KILL_MID_WRITE, str(run / "last.pt"), str(marker)])
    try:
        deadline = time.time() + 120
        while not marker.exists() and proc.poll() is None and time.time() < deadline:
            time.sleep(0.01)
        assert marker.exists(), f"the writer ended ({proc.returncode}) before it was in the middle of a write"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert load_checkpoint(run)["step"] == 1  # the half-written one never replaced it
    assert len(_temps(run)) == 1  # the dead writer's temporary, which is all it left
    assert remove_stale_temps(run) == 1 and _temps(run) == []


def test_the_manifest_is_replaced_whole_or_not_at_all(tmp_path):
    target = tmp_path / "manifest.json"
    atomic_write_json(target, {"v": 1})
    with files_limited_to(64), pytest.raises(OutputWriteError):
        atomic_write_json(target, {"v": 2, "pad": "x" * 500})
    assert json.loads(target.read_text()) == {"v": 1}


def test_writer_threads_record_their_temporaries_safely(tmp_path, monkeypatch):
    """The tile fetcher writes from a thread pool: recording and pruning the process's temporaries must not race
    (CI once failed with "Set changed size during iteration" while pruning)."""
    import threading

    from smartdata import atomic

    monkeypatch.setattr(atomic, "_PRUNE_AT", 0)  # prune on every write, the moment the race needs
    errors: list[BaseException] = []

    def write_many(worker: int) -> None:
        try:
            for i in range(150):
                atomic.atomic_write_bytes(tmp_path / f"w{worker}" / f"{i}.bin", b"x" * 64)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            errors.append(exc)

    threads = [threading.Thread(target=write_many, args=(w,)) for w in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert sum(1 for _ in tmp_path.rglob("*.bin")) == 8 * 150
    assert not list(tmp_path.rglob(".tmp-*"))
