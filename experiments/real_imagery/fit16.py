"""Can satellite only's dense maps memorise 16 frames? Real tiles against rendered world 11 (issue 35).

Satellite only (the shipped recipe, ``pipelines/train_small.toml`` with ``modality = "sat"``) trains 400 fixed steps
(batch 4: 100 passes) on 16 training frames of a dataset (every n/16-th of its sorted training split), one thread
each, side by side; then ``experiments.diagnostics.direction_map`` scores, on those same 16 frames, the run's
predictions and the lanes traced in its dense maps alone. A branch that learns the pixels at all fits 16 frames.

    .venv/bin/python -m experiments.real_imagery.fit16 [--steps 400] [--out out/real_train] \
        [--datasets real sim] [--image-px 500 250]     # the model's input size (default smart_small's 250 x 125)
        [--set model.w_dense=2 train.lr=2e-3]        # any [model.overrides] / [train] value (TOML syntax)

Needs ``out/real_train/real/ds`` (``tiles_training.py``) and ``out/heldout/tune11/ds`` (``experiments.run
--build-worlds``). Writes OUT/fit16_<real|sim>[_<size>][_<settings>]/ (run, splits_fit16.json, direction_map.txt).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from experiments.smart_cli import smart
from experiments.toml_writer import toml_text

ROOT = Path(__file__).resolve().parents[2]
DATASETS = {"real": ROOT / "out/real_train/real/ds", "sim": ROOT / "out/heldout/tune11/ds"}
FRAMES = 16


def pipeline_text(steps: int, image_px: tuple[int, int] | None = None, settings: tuple[str, ...] = ()) -> str:
    base = tomllib.loads((ROOT / "pipelines/train_small.toml").read_text())
    base["model"]["overrides"]["modality"] = "sat"
    if image_px:  # 100 m x 50 m at (h, w) pixels: 250 x 125 is 0.4 m a pixel, 500 x 250 is 0.2 m
        base["model"]["overrides"].update(image_h=image_px[0], image_w=image_px[1])
    base["train"].update(max_steps=steps, max_minutes=0.0, schedule="steps")
    for setting in settings:  # "model.KEY=VALUE" (an override) or "train.KEY=VALUE"
        key, value = setting.split("=", 1)
        section, name = key.split(".", 1)
        table = base["model"]["overrides"] if section == "model" else base[section]
        table[name] = tomllib.loads(f"v = {value}")["v"]
    return toml_text(base, f"experiments/real_imagery/fit16.py: train_small.toml, satellite only, {steps} fixed steps")


def run(
    name: str, ds: Path, out: Path, steps: int, image_px: tuple[int, int] | None = None, settings: tuple[str, ...] = ()
) -> str:
    tags = [f"{steps}steps"] if steps != 400 else []
    tags += ([f"{image_px[0]}x{image_px[1]}"] if image_px else []) + [s.split(".", 1)[1] for s in settings]
    folder = out / "_".join([f"fit16_{name}", *tags])
    folder.mkdir(parents=True, exist_ok=True)
    train = sorted(json.loads((ds / "splits.json").read_text())["train"])
    splits = folder / "splits_fit16.json"
    splits.write_text(json.dumps({"train": train[:: len(train) // FRAMES][:FRAMES], "val": [], "test": []}))
    pipe = folder / "pipeline.toml"
    pipe.write_text(pipeline_text(steps, image_px, settings))
    (folder / "train.log").unlink(missing_ok=True)
    smart(
        ["train", pipe, "--data", ds, "--splits", splits, "--out", folder / "run", "--overwrite"],
        folder / "train.log",
        threads=1,
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    diag = [sys.executable, "-m", "experiments.diagnostics.direction_map", folder / "run", "--data", ds]
    diag += ["--splits", splits, "--split", "train", "--frames", FRAMES]
    text = subprocess.run(list(map(str, diag)), check=True, env=env, capture_output=True, text=True, cwd=ROOT).stdout
    (folder / "direction_map.txt").write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.real_imagery.fit16", description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--out", type=Path, default=ROOT / "out/real_train")
    ap.add_argument("--datasets", nargs="+", choices=sorted(DATASETS), default=["real", "sim"])
    ap.add_argument("--image-px", nargs=2, type=int, metavar=("H", "W"), help="the model's input size in pixels")
    ap.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE", help="model.* or train.* values")
    args = ap.parse_args(argv)
    chosen = {n: DATASETS[n] for n in args.datasets}
    image_px = tuple(args.image_px) if args.image_px else None
    bad = [s for s in args.set if not re.fullmatch(r"(model|train)\.\w+=.+", s)]
    if bad:
        print(f"error: --set takes model.KEY=VALUE or train.KEY=VALUE, got {' '.join(bad)}", file=sys.stderr)
        return 2
    missing = [str(d) for d in chosen.values() if not (d / "splits.json").is_file()]
    if missing:
        print(f"error: no dataset {', '.join(missing)} (see the docstring)", file=sys.stderr)
        return 2
    with ThreadPoolExecutor(2) as pool:
        jobs = {n: pool.submit(run, n, d, args.out, args.steps, image_px, tuple(args.set)) for n, d in chosen.items()}
        for name, job in jobs.items():
            print(f"{name}:\n{job.result()}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
