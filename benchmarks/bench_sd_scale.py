"""Benchmark: a build whose ``[sd] source`` is a state-size OSM file, against the per-scenario extracts.

Workload: a synthetic state extract (``sd/synthetic_extract.py``): the real Austin roads of the SD++ sample
(complete ways of the 5 ATX scenarios' extracts) inside ``--filler-ways`` filler highways over a
``--span-km`` square (default 2,000,000 ways over 500 km × 500 km), cached under
``cache/bench_sd_scale/`` keyed by its parameters. Measured in the same run:

* clip: time and peak RSS of clipping the file to the ATX footprints (a subprocess, so RSS is its own);
* legacy baseline: what every worker did before (read every highway way of the file into Python), time
  and peak RSS (a subprocess);
* builds: frames/s and worker peak RSS of the ATX build from the per-scenario extracts (``per-input``) and
  from the state file (clip included, then warm: clip cached); the SD columns must be identical.

Projection to a real state extract: the clip streams the file (3 passes) at the measured rate of input
ways per second, t_clip(state) = t_clip × (ways_state / ways_here), once per (source, footprints) and then
cached; a worker's RSS does not depend on the source size (the test suite checks < 20 % at 10×).

    .venv/bin/python benchmarks/bench_sd_scale.py [--filler-ways 2000000] [--span-km 500]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from smartdata.sd.osm_file import read_osm_file  # noqa: E402
from smartdata.sd.synthetic_extract import write_synthetic_state  # noqa: E402

ATX_SCENARIOS = ("194e339a", "4e0f3808", "55d42154", "62e4bd32", "c01248e9")
SD_COLUMNS = ["frame_id", "sd_points", "sd_highway", "sd_lanes", "sd_oneway", "sd_way_id", "sd_road_class"]
TEXAS_HIGHWAY_WAYS = 4_000_000  # order of magnitude of highway ways in texas-latest.osm.pbf (2024)


def _atx_dirs() -> list[Path]:
    base = ROOT / "data" / "samples" / "av2_sdplusplus"
    return sorted(p for p in base.iterdir() if p.is_dir() and p.name[:8] in ATX_SCENARIOS)


def _real_roads():
    recs = {}
    for d in _atx_dirs():
        for r in read_osm_file(next(d.glob("*.osm"))).records:
            recs[r.way_id] = r
    return list(recs.values())


def _legacy_read(path: str, q) -> None:
    t0 = time.perf_counter()
    n = len(read_osm_file(path).records)
    q.put((time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, n))


def _clip(args, q) -> None:
    from smartdata.dataset.build import discover_all, plan_request
    from smartdata.dataset.pipeline_config import load_pipeline
    from smartdata.dataset.plan import plan_frames
    from smartdata.dataset.sd_extracts import prepare_extracts

    cfg = load_pipeline(args)
    inputs, _ = discover_all(cfg, False)
    plan = plan_frames(inputs, plan_request(cfg), 1)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    _, reports = prepare_extracts(cfg, plan.points_by_city)
    q.put(
        (
            time.perf_counter() - t0,
            resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            rss0,
            reports[0].ways_kept if reports else 0,
        )
    )


def _in_subprocess(target, arg):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=target, args=(arg, q))
    p.start()
    out = q.get()
    p.join()
    return out


def _pipeline(path: Path, root: Path, cache: Path, sd: str) -> Path:
    path.write_text(f"""[dataset]
name = "bench"
cache_root = "{cache}"
[inputs]
roots = ["{root}"]
[sampling]
rate_hz = 1.0
[sd]
source = "{sd}"
[imagery]
source = "simulated"
[output]
inputs_per_task = 1
""")
    return path


def _build(pipe: Path, out: Path) -> dict:
    t0 = time.perf_counter()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "smartmodel.cli",
            "dataset",
            "build",
            str(pipe),
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-preview",
            "--overwrite",
        ],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        raise SystemExit(r.stderr[-3000:])
    m = json.loads((out / "manifest.json").read_text())
    m["wall_s"] = time.perf_counter() - t0
    return m


def _sd_rows(ds: Path) -> dict:
    from smartdata.shards.reader import DatasetReader

    return {r["frame_id"]: r for r in DatasetReader(ds).iter_rows(columns=SD_COLUMNS)}


def _polylines(row: dict) -> set:
    """Each polyline as (points rounded to 1 mm, attributes): the local projection centre of an index (the mean
    of its roads) differs between a scenario's extract and the city's clip, which moves float32 ego points by
    far less than 1 mm."""
    attrs = SD_COLUMNS[2:]
    return {
        (json.dumps([[round(v, 3) for v in p] for p in row["sd_points"][i]]),)
        + tuple(json.dumps(row[c][i]) for c in attrs)
        for i in range(len(row["sd_way_id"]))
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--filler-ways", type=int, default=2_000_000)
    ap.add_argument("--span-km", type=float, default=500.0)
    ap.add_argument("--skip-legacy", action="store_true", help="skip the whole-file read (needs GBs of RAM)")
    a = ap.parse_args()
    big = ROOT / "cache" / "bench_sd_scale" / f"state-{a.filler_ways}-{a.span_km:g}km-seed0-v1.osm.pbf"
    if big.is_file():
        print(f"synthetic state extract: {big} (cached, {big.stat().st_size / 1e6:.0f} MB)")
    else:
        t0 = time.perf_counter()
        info = write_synthetic_state(big, _real_roads(), a.filler_ways, span_km=a.span_km)
        print(
            f"synthetic state extract: {big} generated in {time.perf_counter() - t0:.1f} s: {info['filler_ways']} "
            "filler + "
            f"{info['real_ways']} real ways, {info['nodes']} nodes, {info['bytes'] / 1e6:.0f} MB, {a.span_km:g} km "
            "square"
        )
    ways_total = a.filler_ways + len(_real_roads())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        root = tmp / "in"
        root.mkdir()
        for d in _atx_dirs():
            shutil.copytree(d, root / d.name)
        cache = tmp / "cache"
        ref = _build(_pipeline(tmp / "ref.toml", root, cache, "per-input"), tmp / "ref")  # also renders the imagery
        ref = _build(_pipeline(tmp / "ref.toml", root, cache, "per-input"), tmp / "ref")
        state_pipe = _pipeline(tmp / "state.toml", root, cache, str(big))
        clip_s, clip_rss, rss_before, kept = _in_subprocess(_clip, str(state_pipe))
        shutil.rmtree(cache / "sd_clips")
        cold = _build(state_pipe, tmp / "state")
        warm = _build(state_pipe, tmp / "state")
        a_rows, b_rows = _sd_rows(tmp / "ref"), _sd_rows(tmp / "state")
        same = sum(1 for k in a_rows if k in b_rows and _polylines(a_rows[k]) == _polylines(b_rows[k]))
        subset = all(_polylines(a_rows[k]) <= _polylines(b_rows[k]) for k in a_rows if k in b_rows)
        frames = ref["counts"]["frames"]
        print(
            f"frames: {frames} (5 ATX scenarios at 1 Hz); SD columns equal (1 mm) per-input vs state file on {same} of "
            f"{len(a_rows)} frames; on every frame each per-input polyline is in the state build: {subset} "
            "(the state build adds the ways a scenario's 200 m extract cut at its edge, which per-input drops)"
        )
        print(
            f"clip: {clip_s:.1f} s for {ways_total} highway ways in ({ways_total / clip_s:,.0f} ways/s), {kept} kept; "
            f"peak RSS {clip_rss:.0f} MB (process before clipping: {rss_before:.0f} MB)"
        )
        if not a.skip_legacy:
            leg_s, leg_rss, n = _in_subprocess(_legacy_read, str(big))
            print(
                f"legacy (before): every worker read {n} ways into Python: {leg_s:.1f} s, peak RSS {leg_rss:.0f} MB "
                "per worker "
                f"→ one worker's read takes {leg_s / clip_s:.2f}× the clip, which runs once instead of once per "
                "worker; "
                f"worker RSS ratio legacy / now = {leg_rss / max(warm['build']['worker_peak_rss_mb'], 1):.1f}×"
            )
        for name, m in (
            ("per-input extracts", ref),
            ("state file, clip included", cold),
            ("state file, clip cached", warm),
        ):
            print(
                f"build from {name}: {m['wall_s']:.1f} s wall, {frames / m['wall_s']:.2f} frames/s, "
                f"worker peak RSS {m['build']['worker_peak_rss_mb']:.0f} MB"
            )
        print(f"ratio frames/s state (clip cached) / per-input: {ref['wall_s'] / warm['wall_s']:.2f}")
        t_state = clip_s * TEXAS_HIGHWAY_WAYS / ways_total
        print(
            f"projection: clipping a {TEXAS_HIGHWAY_WAYS:,}-highway-way state extract ≈ clip_s × "
            f"{TEXAS_HIGHWAY_WAYS:,} / {ways_total:,}"
            f" = {t_state / 60:.1f} min once per city (node count scales with it; real files also hold non-highway "
            "nodes, read in passes 1 and 3 at the same per-node rate)"
        )
        print("(2 shared cores: timings are noisy)")


if __name__ == "__main__":
    main()
