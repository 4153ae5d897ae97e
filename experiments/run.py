"""Run experiment rows: train a row on a world, calibrate it, predict and score every world's validation split.

    python -m experiments.run ROW [ROW ...] --world tune11 --seed 0 --minutes 20 [--out out/heldout] [--jobs 2]
    python -m experiments.run --build-worlds [--out out/heldout]
    python -m experiments.run --check-rows
    python -m experiments.run ROW [ROW ...] --seed 0 --score-only --eval-worlds tune12   # a world added later

A ROW is a file name of experiments/rows/ (``sat``) or a path to a row file. A world is a folder OUT/<world>/ with a
dataset ds/ and its splits.json: the worlds of ``--build-worlds`` (experiments/worlds.py), or any dataset put there
(a symbolic link will do); its validation ground truth gt_val.json is written when missing. For a row R, seed S:

    smart train OUT/run_R_sS/pipeline.toml --data OUT/<world>/ds --modality … --seed S --max-minutes M --out RUN
    smart calibrate RUN --data OUT/<world>/ds
    smart predict RUN --data OUT/<each world>/ds --split val --out OUT/<each world>/pred_R_sS.json
    smart eval --gt OUT/<each world>/gt_val.json --pred … --json > OUT/<each world>/eval_R_sS.json

pipeline.toml is pipelines/train_small.toml with the row's settings (experiments/rows.py); the logs go to
RUN/train.log, calibrate.log and predict.log. Every process runs on ``--threads`` threads (OMP_NUM_THREADS; the
budget counts CPU time, as train_small.toml says); ``--jobs 2`` trains two rows side by side (two cores).
``python -m experiments.table OUT`` prints the results.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from .rows import Row, RowError, all_row_paths, load_row, row_path
from .smart_cli import StepFailed, smart
from .table import eval_line, last_step
from .worlds import WORLDS, build_world, validation_gt, world_folders

LOGS = ("train.log", "calibrate.log", "predict.log")


def run_row(
    row: Row,
    out: Path,
    world: str,
    seed: int,
    minutes: float,
    threads: int,
    worlds: list[Path],
    score_only: bool = False,
) -> list[str]:
    """Train, calibrate, predict and score one row; one summary line per evaluation world. ``score_only``: the run
    trained already (a world added later): predict and score only."""
    tag = f"{row.name}_s{seed}"
    run = out / f"run_{tag}"
    if score_only and not (run / "topology_calibration.json").is_file():
        raise StepFailed(f"{run}: no calibrated run to score (train the row first, without --score-only)")
    run.mkdir(parents=True, exist_ok=True)
    for name in LOGS if not score_only else ():
        (run / name).unlink(missing_ok=True)
    for folder in worlds:  # a failed row must not leave an earlier run's scores behind
        (folder / f"eval_{tag}.json").unlink(missing_ok=True)
    if not score_only:
        pipeline = run / "pipeline.toml"
        pipeline.write_text(row.pipeline_text(seed=seed, max_minutes=minutes))
        data = out / world / "ds"
        train = ["train", pipeline, "--data", data, "--modality", row.modality, "--seed", seed]
        smart([*train, "--max-minutes", minutes, "--out", run, "--overwrite"], run / "train.log", threads=threads)
        smart(["calibrate", run, "--data", data, "--workers", 0], run / "calibrate.log", threads=threads)
    lines = []
    for folder in worlds:
        pred, scores = folder / f"pred_{tag}.json", folder / f"eval_{tag}.json"
        predict = ["predict", run, "--data", folder / "ds", "--split", "val", "--out", pred, "--workers", 0]
        smart([*predict, "--no-progress"], run / "predict.log", threads=threads)
        smart(["eval", "--gt", folder / "gt_val.json", "--pred", pred, "--json"], run / "predict.log", stdout=scores)
        lines.append(f"{tag} on {folder.name}: steps {last_step(run)}  {eval_line(scores)}")
    return lines


def run_rows(args: argparse.Namespace, rows: list[Row]) -> int:
    if len({r.name for r in rows}) < len(rows):
        raise SystemExit("error: a row is named twice (each row trains into one run folder)")
    if not (args.out / args.world / "ds" / "splits.json").is_file():
        raise SystemExit(
            f"error: {args.out / args.world / 'ds'}: no dataset with a splits.json; build the worlds with "
            "--build-worlds, or put a dataset there"
        )
    found = {p.name: p for p in world_folders(args.out)}
    names = args.eval_worlds or [args.world] + sorted(set(found) - {args.world})
    missing = [n for n in names if n not in found]
    if missing:
        raise SystemExit(f"error: no world {', '.join(missing)} in {args.out} (worlds: {', '.join(found)})")
    worlds = [found[n] for n in names]
    for folder in worlds:  # before the jobs start: two jobs must not write one file
        validation_gt(folder)
    failed = 0
    with ThreadPoolExecutor(args.jobs) as pool:
        jobs = {
            pool.submit(
                run_row, r, args.out, args.world, args.seed, args.minutes, args.threads, worlds, args.score_only
            ): r
            for r in rows
        }
        for job in as_completed(jobs):
            try:
                print("\n".join(job.result()), flush=True)
            except StepFailed as exc:
                failed += 1
                print(f"row {jobs[job].name} failed: {exc}", file=sys.stderr, flush=True)
    return 1 if failed else 0


def check_rows(paths: list[Path]) -> int:
    """Every row file parses and names only known settings; one line per bad file."""
    bad = 0
    for path in paths:
        try:
            load_row(path)
        except RowError as exc:
            bad += 1
            print(f"error: {exc}", file=sys.stderr)
    print(f"{len(paths) - bad} of {len(paths)} row files valid")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.run", description=__doc__.splitlines()[0])
    ap.add_argument("rows", nargs="*", help="row names (experiments/rows/NAME.toml) or row files")
    ap.add_argument("--world", default="tune11", help="the world trained on: OUT/WORLD/ds")
    ap.add_argument("--seed", type=int, default=0, help="the run's [train] seed")
    ap.add_argument("--minutes", type=float, default=20.0, help="training budget per row ([train] max_minutes)")
    ap.add_argument("--out", type=Path, default=Path("out/heldout"), help="the worlds' folder; runs go beside them")
    ap.add_argument("--eval-worlds", nargs="+", help="the worlds scored (default: every world of OUT)")
    ap.add_argument("--threads", type=int, default=1, help="OMP_NUM_THREADS of every step (default 1; 0: unset)")
    ap.add_argument("--jobs", type=int, default=1, help="rows trained side by side (default 1)")
    ap.add_argument("--score-only", action="store_true", help="score runs trained already on --eval-worlds")
    ap.add_argument("--build-worlds", action="store_true", help="build the tuning and test worlds in OUT")
    ap.add_argument("--check-rows", action="store_true", help="validate the row files (all, or the ROWs named)")
    args = ap.parse_args(argv)
    if args.jobs < 1 or args.threads < 0 or args.minutes < 0:
        ap.error("--jobs must be ≥ 1, --threads ≥ 0 and --minutes ≥ 0")
    if args.check_rows:
        return check_rows([row_path(r) for r in args.rows] or all_row_paths())
    try:
        rows = [load_row(row_path(r)) for r in args.rows]  # every row is checked before anything trains
        if args.build_worlds:
            for world in WORLDS:
                build_world(args.out, world)
                print(f"world {world.name}: {args.out / world.name}", flush=True)
        if not rows and not args.build_worlds:
            ap.error("name at least one row, or --build-worlds, or --check-rows")
        return run_rows(args, rows) if rows else 0
    except (RowError, StepFailed) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
