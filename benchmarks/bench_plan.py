"""Benchmark: frame planning in the worker pool (poses, footprints, unique zoom-20 tile sets), with a
projection to the full AV2 motion-forecasting set (225k scenarios) on 16 cores.

Workload: ``--scenarios`` scenario folders made cheaply from the 8 real SD++ scenarios: each folder holds
symbolic links to one sample's parquet and map under a new id (the planner reads them as distinct inputs;
their poses repeat, so the unique tile set is that of the 8 samples). Sampling at 0.5 Hz as the full
pipeline, tile sets for 256-px tiles at zoom 20. Baseline in the same run: the same inputs planned on one
core (a subset of ``--baseline-scenarios``, per-scenario time scaled).

Projection: t(225k, 16 cores) = t_per_scenario_1core × 225,000 / (16 × e), with e the parallel efficiency
measured here (2 workers vs 1); merging sets in the main process is included in the measured times.

    .venv/bin/python benchmarks/bench_plan.py [--scenarios 20000] [--workers 2]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from smartdata.av2.inputs import discover_inputs  # noqa: E402
from smartdata.dataset.plan import PlanRequest, plan_frames  # noqa: E402

FULL_SCENARIOS = 225_000
CORES = 16


def _make_inputs(root: Path, n: int) -> None:
    samples = sorted(p for p in (ROOT / "data" / "samples" / "av2_sdplusplus").iterdir() if p.is_dir())
    for k in range(n):
        src = samples[k % len(samples)]
        sid = str(uuid.UUID(int=k))
        d = root / sid
        d.mkdir(parents=True)
        (d / f"scenario_{sid}.parquet").symlink_to(next(src.glob("scenario_*.parquet")))
        (d / f"log_map_archive_{sid}.json").symlink_to(next(src.glob("log_map_archive_*.json")))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", type=int, default=20_000)
    ap.add_argument("--baseline-scenarios", type=int, default=1_000)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    req = PlanRequest(rate_hz=0.5, drop_still_m=0.0, tile_size_px=256, zoom=20, res_m_per_px=0.2)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        _make_inputs(Path(tmp), a.scenarios)
        inputs = discover_inputs(tmp)
        print(
            f"{len(inputs)} scenario folders (links to the 8 samples) made and discovered in "
            f"{time.perf_counter() - t0:.1f} s"
        )
        base = plan_frames(inputs[: a.baseline_scenarios], req, 1)
        per_1 = base.seconds / a.baseline_scenarios
        print(
            f"baseline, 1 core: {a.baseline_scenarios} scenarios in {base.seconds:.1f} s = {per_1 * 1000:.1f} "
            "ms/scenario"
        )
        plan = plan_frames(inputs, req, a.workers)
        per_w = plan.seconds / len(inputs)
        eff = per_1 / (per_w * a.workers)
        print(
            f"pool, {a.workers} workers: {len(inputs)} scenarios, {plan.frames} frames, {len(plan.tiles)} unique "
            "tiles in "
            f"{plan.seconds:.1f} s = {len(inputs) / plan.seconds:.0f} scenarios/s; speed-up vs 1 core "
            f"{per_1 / per_w:.2f}× "
            f"(efficiency {eff:.2f})"
        )
        t_full = per_1 * FULL_SCENARIOS / (CORES * min(eff, 1.0))
        print(
            f"projection: {FULL_SCENARIOS:,} scenarios on {CORES} cores ≈ {per_1 * 1000:.1f} ms × {FULL_SCENARIOS:,} / "
            f"({CORES} × {min(eff, 1.0):.2f}) = {t_full / 60:.1f} min"
        )
        print("(2 cores shared with other jobs: timings are noisy)")


if __name__ == "__main__":
    main()
