"""Benchmark: `smart eval` end to end (a subprocess, as a user runs it), load and metric time apart, per input form.

Workloads (seeded, 1,000 frames): **intersections** (``workloads.intersection_workload``: lane networks of 3- and
4-arm intersections, ≈ 42 GT lanes and 100 predictions a frame, lanes starting where others end, predictions 0–3 m
off their lanes, near-duplicates and neighbour-lane false positives; what a user sees) and **random scatter**
(``workloads.evaluation_workload``, 40 random lanes a frame: most pairs are skipped by the end-point bound).
Predictions are written as `smart predict` writes them (JSON, ``indent=1``), and as ``.npz`` and the official
``.pkl`` with ``smartmodel.evaluation.write.write_predictions``; ground truth as JSON.

Baseline, measured in the same run: the evaluator of commit ``911f403`` (before issue 16: stdlib JSON with the
garbage collector on, lane-by-lane arrays, the ``[B, n, m]`` Fréchet loop), extracted with ``git show`` and run in
a subprocess over the same files. Every figure is the min–max of ``--repeats`` runs; wall time and CPU time
(user + sys) of the subprocess. On a shared machine, CPU time is the steadier figure.

    .venv/bin/python benchmarks/bench_eval_e2e.py [--frames 1000] [--repeats 3] [--workdir /tmp/smart-bench-eval]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from smartdata.json_map_writer import JsonMapWriter  # noqa: E402
from smartmodel.evaluation.evaluate import evaluate  # noqa: E402
from smartmodel.evaluation.io import load_lane_sets  # noqa: E402
from smartmodel.evaluation.write import write_ground_truth, write_predictions  # noqa: E402
from workloads import evaluation_workload, intersection_workload  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE_COMMIT = "911f403"
ONE_THREAD = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
HARNESS = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from {pkg}.evaluation.evaluate import evaluate
from {pkg}.evaluation.io import load_lane_sets
t0 = time.perf_counter()
gt, pred = load_lane_sets(sys.argv[2], True), load_lane_sets(sys.argv[3], False)
t1 = time.perf_counter()
r = evaluate(gt, pred)
print(json.dumps({{"load_s": t1 - t0, "metric_s": time.perf_counter() - t1, "DET_l": r.DET_l, "TOP_ll": r.TOP_ll}}))
"""


def write_workload(folder: Path, name: str, frames: int) -> dict[str, Path]:
    """The workload's files, reused when ``folder`` already holds them for these frames."""
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        "gt": folder / "gt.json",
        "json": folder / "pred.json",
        "npz": folder / "pred.npz",
        "pkl": folder / "pred.pkl",
        "gt_npz": folder / "gt.npz",
    }
    stamp = folder / "frames.txt"
    if stamp.is_file() and stamp.read_text() == str(frames) and all(p.is_file() for p in files.values()):
        return files
    gt, pred = (intersection_workload if name == "intersections" else evaluation_workload)(frames)
    for path, data in ((files["gt"], gt), (files["json"], pred)):
        with JsonMapWriter(path) as w:  # the bytes `smart predict` writes
            for k, v in data.items():
                w.write(k, v)
    write_predictions(files["npz"], pred)
    write_predictions(files["pkl"], pred)
    write_ground_truth(files["gt_npz"], gt)  # what `smart convert gt.json --gt --out gt.npz` writes
    stamp.write_text(str(frames))
    return files


def baseline_package(workdir: Path) -> Path:
    """The evaluator of ``BASELINE_COMMIT`` as package ``smartmodel_before`` under ``workdir``."""
    pkg = workdir / "before" / "smartmodel_before"
    names = subprocess.run(
        ["git", "ls-tree", "--name-only", BASELINE_COMMIT, "src/smartmodel/evaluation/"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    (pkg / "evaluation").mkdir(parents=True, exist_ok=True)
    for rel in names + ["src/smartmodel/errors.py"]:
        body = subprocess.run(
            ["git", "show", f"{BASELINE_COMMIT}:{rel}"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
        (pkg / rel.removeprefix("src/smartmodel/")).write_text(body)
    (pkg / "__init__.py").write_text("")
    return pkg.parent


def run(cmd: list[str]) -> tuple[float, float, str]:
    """(wall s, CPU s of the child, stdout)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=ONE_THREAD, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{r.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), r.stdout


def span(values: list[float]) -> str:
    return f"{min(values):5.2f}–{max(values):5.2f}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "smart-bench-eval")
    args = ap.parse_args()
    before = baseline_package(args.workdir)
    print(
        f"smart eval end to end, {args.frames} frames, one thread, min–max of {args.repeats} runs "
        f"(shared machine: wall times are noisy)"
    )
    print(
        f"{'workload':14s} {'input':22s} {'load s':>12s} {'metric s':>12s} {'wall s':>12s} {'CPU s':>12s} "
        f"{'vs before':>9s}"
    )
    for name in ("intersections", "random scatter"):
        files = write_workload(args.workdir / name.replace(" ", "_"), name, args.frames)
        size_mb = {k: p.stat().st_size / 1e6 for k, p in files.items()}
        walls_before, cpus_before, split_before = [], [], []
        for _ in range(args.repeats):
            w, c, out = run(
                [
                    sys.executable,
                    "-c",
                    HARNESS.format(pkg="smartmodel_before"),
                    str(before),
                    str(files["gt"]),
                    str(files["json"]),
                ]
            )
            walls_before.append(w), cpus_before.append(c), split_before.append(json.loads(out))
        ref = split_before[0]
        print(
            f"{name:14s} {'before: JSON':22s} {span([s['load_s'] for s in split_before]):>12s} "
            f"{span([s['metric_s'] for s in split_before]):>12s} {span(walls_before):>12s} {span(cpus_before):>12s} "
            f"{'1.0x':>9s}"
        )
        gt_sets = load_lane_sets(files["gt"], True)
        for form in ("json", "npz", "pkl", "npz + GT npz"):
            pred_file = files[form.split()[0]]
            gt_file = files["gt_npz" if "GT" in form else "gt"]
            loads, metrics, walls, cpus = [], [], [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                pred = load_lane_sets(pred_file, False)
                loads.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                res = evaluate(gt_sets, pred)
                metrics.append(time.perf_counter() - t0)
                w, c, out = run(
                    [
                        sys.executable,
                        "-m",
                        "smartmodel.cli",
                        "eval",
                        "--gt",
                        str(gt_file),
                        "--pred",
                        str(pred_file),
                        "--json",
                    ]
                )
                walls.append(w), cpus.append(c)
                cli = json.loads(out)
                assert abs(cli["DET_l"] - ref["DET_l"]) < 1e-12 and abs(cli["TOP_ll"] - ref["TOP_ll"]) < 1e-12, (
                    cli,
                    ref,
                )
            del pred
            label = f"now: {form} ({size_mb[form.split()[0]]:.0f} MB)"
            print(
                f"{name:14s} {label:22s} {span(loads):>12s} {span(metrics):>12s} {span(walls):>12s} {span(cpus):>12s} "
                f"{min(walls_before) / min(walls):8.1f}x"
            )
        print(
            f"{'':14s} (ground truth: {size_mb['gt']:.0f} MB JSON or {size_mb['gt_npz']:.0f} MB .npz, loaded in every "
            f"run; load s = predictions only; "
            f"DET_l {res.DET_l:.4f}, TOP_ll {res.TOP_ll:.4f}, identical to before)"
        )
    goal_json = "≤ 3 s (JSON), ≤ 2 s (npz) end to end on the intersection workload, one core"
    print(f"goal: {goal_json}; compare the 'wall s' and 'CPU s' columns")


if __name__ == "__main__":
    main()
