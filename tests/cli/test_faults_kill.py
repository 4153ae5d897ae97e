"""A build killed with kill -9 at seeded random moments, several times over (while rendering its imagery, between
and inside tasks), then run again: the same shards as a build that was never killed, and no temporary left."""

from __future__ import annotations

import json
import os
import random
import signal
import time
from pathlib import Path

from tests.conftest import copy_scenarios, smart, write_pipeline
from tests.faults_support import start_smart


def _digests(ds: Path) -> list[str]:
    return sorted(s["sha256"] for s in json.loads((ds / "manifest.json").read_text())["shards"])


def test_repeated_kill_9_of_a_build_then_a_rerun_gives_the_shards_of_a_clean_build(tmp_path, sim_cache):
    root = copy_scenarios(tmp_path / "in", which=[1, 2])
    clean = write_pipeline(tmp_path / "clean.toml", [root], sim_cache, inputs_per_task=1)
    r = smart("dataset", "build", clean, "--out", tmp_path / "clean", "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr[-2000:]
    cache = tmp_path / "cache"  # a cold cache: the first kills land while the imagery is rendered
    pipe = write_pipeline(tmp_path / "p.toml", [root], cache, inputs_per_task=1)
    out = tmp_path / "ds"
    rng = random.Random(32)
    killed = 0
    for _ in range(3):
        proc = start_smart(["dataset", "build", pipe, "--out", out, "--workers", "2", "--no-preview"])
        time.sleep(rng.uniform(0.4, 2.5))
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            killed += 1
        proc.communicate(timeout=120)
    assert killed >= 2
    time.sleep(0.5)  # orphaned pool workers of a killed build notice their parent is gone
    r = smart("dataset", "build", pipe, "--out", out, "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr[-2000:]
    assert _digests(out) == _digests(tmp_path / "clean")
    assert [p.name for p in out.rglob(".tmp-*")] == []
    assert [p.name for p in (cache / "sim_imagery").glob(".tmp-*")] == []  # the killed renders' temporaries
