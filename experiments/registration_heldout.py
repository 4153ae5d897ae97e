"""The held-out worlds scored three ways (issues 29, 30): imagery registration as the checkpoint carried it, as the
data step estimates it on each world's own training split, and as the world drew it.

    python -m experiments.registration_heldout OUT RUN… [--jobs 2]

OUT is the folder of ``python -m experiments.run`` (worlds OUT/<world>/ds with splits.json, runs OUT/run_R_sS/,
trained and calibrated); RUN names a run folder's tag (``sat_s0``). For every world:

1. ``smart dataset register OUT/<world>/ds --split train`` (the data step: the world's geo-disjoint training
   split, never its validation frames) → registration.json, kept as OUT/<world>/registration/estimated.json;
2. every RUN predicts the validation split with that registration → OUT/<world>/registration/estimated/;
3. registration.json rewritten with the offset the world drew (``world/world.json``,
   ``georegistration_offset_m``; method "given") and every RUN predicts again → OUT/<world>/registration/true/;
4. registration.json is put back to the estimate (what a user's data step leaves).

The third condition, a checkpoint's own stored offsets applied to every world (a model trained before the data
step existed stores its training world's offset for city SIM, and every world is city SIM), is what
``experiments.run`` scored when its runs were made: OUT/<world>/eval_R.json, or
OUT/<world>/registration/checkpoint/eval_R.json where it was moved aside for the estimated condition's scores
(what a model of today scores, and what ``experiments.table`` then reads). The table prints all three.
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .smart_cli import smart
from .table import THRESHOLDS_M
from .worlds import validation_gt, world_folders

CONDITIONS = ("checkpoint", "estimated", "true")


def drawn_offset_m(world: Path) -> tuple[float, float]:
    east, north = json.loads((world / "world" / "world.json").read_text())["imagery"]["georegistration_offset_m"]
    return float(east), float(north)


def register(world: Path) -> dict:
    """The data step on the world's training split; the registration as written."""
    folder = world / "registration"
    folder.mkdir(exist_ok=True)
    ds = world / "ds"
    smart(["dataset", "register", ds, "--split", "train"], folder / "register.log")
    text = (ds / "registration.json").read_text()
    (folder / "estimated.json").write_text(text)
    return json.loads(text)


def write_true_offset(world: Path, estimated: dict) -> None:
    east, north = drawn_offset_m(world)
    doc = json.loads(json.dumps(estimated))
    for area in doc["areas"]:
        area.update(offset_m=[east, north], method="given", note="the offset the world drew (world.json)")
    tmp = world / "ds" / ".tmp-registration.json"
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(world / "ds" / "registration.json")


def predict(out: Path, world: Path, tag: str, condition: str) -> None:
    folder = world / "registration" / condition
    folder.mkdir(parents=True, exist_ok=True)
    pred, scores, log = folder / f"pred_{tag}.json", folder / f"eval_{tag}.json", folder / f"{tag}.log"
    run = out / f"run_{tag}"
    smart(["predict", run, "--data", world / "ds", "--split", "val", "--out", pred, "--no-progress"], log, threads=1)
    smart(["eval", "--gt", validation_gt(world), "--pred", pred, "--json"], log, stdout=scores)


def scores_path(world: Path, tag: str, condition: str) -> Path:
    kept = world / "registration" / condition / f"eval_{tag}.json"
    return world / f"eval_{tag}.json" if condition == "checkpoint" and not kept.is_file() else kept


def cell(path: Path) -> str:
    if not path.is_file():
        return "—"
    d = json.loads(path.read_text())
    return f"{d['DET_l']:.4f} / {d['TOP_ll']:.4f} ({d['DET_l_per_threshold'][THRESHOLDS_M[0]]:.3f})"


def table(out: Path, tags: list[str]) -> str:
    lines = [
        "| world | drawn offset (e, n) m | estimated (e, n) m | run | checkpoint's offset | estimated | true |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for world in world_folders(out):
        est_file = world / "registration" / "estimated.json"
        areas = json.loads(est_file.read_text())["areas"] if est_file.is_file() else []
        est = areas[0]["offset_m"] if areas and areas[0]["offset_m"] is not None else None
        e, n = drawn_offset_m(world)
        est_text = "none" if est is None else f"{est[0]:+.2f}, {est[1]:+.2f} (error {math.dist(est, (e, n)):.2f})"
        for tag in tags:
            cells = " | ".join(cell(scores_path(world, tag, c)) for c in CONDITIONS)
            lines.append(f"| {world.name} | {e:+.2f}, {n:+.2f} | {est_text} | {tag} | {cells} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.registration_heldout", description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("runs", nargs="+", help="run tags: OUT/run_TAG (satellite models; SD only reads no imagery)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    if not args.table_only:
        worlds = world_folders(args.out)
        with ThreadPoolExecutor(args.jobs) as pool:
            estimates = dict(zip(worlds, pool.map(register, worlds)))
            for condition in ("estimated", "true"):
                if condition == "true":
                    for world in worlds:
                        write_true_offset(world, estimates[world])
                jobs = [pool.submit(predict, args.out, w, t, condition) for w in worlds for t in args.runs]
                for job in jobs:
                    job.result()
        for world in worlds:  # what the data step leaves
            tmp = world / "ds" / ".tmp-registration.json"
            tmp.write_text((world / "registration" / "estimated.json").read_text())
            tmp.replace(world / "ds" / "registration.json")
    print(table(args.out, args.runs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
