"""Experiment 2 of issue 35, the training: satellite only and SD + satellite (a) trained on a simulated world only,
(b) on the real tiles only, (c) on both, scored on the held-out Miami tiles.

Needs ``out/real_tiles/by_tile/`` (``build_tiles.py``) and the held-out worlds of ``experiments.run``
(``out/heldout/tune11`` and its runs ``run_sat_sS`` / ``run_both_sS``: the simulated-only models, (a)). Writes an
``experiments.run`` folder ``out/real_train/`` (git-ignored) with three worlds, every dataset a folder of symlinked
shards with its own manifest and ``splits.json``:

* ``real/ds``: the non-Miami tiles (Boston, Phoenix, Seattle: 17 tiles), all ``train``;
* ``mix/ds``: world 11's training frames and the same real tiles, all ``train``, with world 11's
  ``registration.json`` (its area is ``SIM``; the tiles' areas are their own images and stay uncorrected);
* ``miami/ds``: the Miami tiles (14), ``val`` = every ``--every``-th of their frames in frame-id order (the frames
  are drive frames 10 m apart, both ways: neighbours overlap by 90 m);
* ``miami_reg/ds``: the same frames with a ``registration.json`` estimated on them (``smart dataset register``): the
  tiles whose marking estimate is confident (6 of 14) have their imagery moved onto their own hand-drawn lanes. The
  labels' own offset, measured: scored with ``--eval-worlds miami_reg`` (or ``--score-only``), not a held-out figure,
  since the offsets come from the scored frames' lanes;
* ``sim_rs``: world 11 rebuilt with the renderer's ``real_stats`` style (experiment 3's levers), (d);
* ``ft``: a link to ``real``, for (e): the rows ``sat_ft`` / ``both_ft`` start from the seed-0 world-11 models
  (``[train] init_weights``) and fine-tune on the real tiles over the steps of (b).

Then, per seed: (d), (b) and (c) train through ``experiments.run`` (rows ``sat_sim_rs``: satellite only, the
renderer acts on pixels; ``sat_real``, ``both_real``, ``sat_mix``, ``both_mix`` of ``experiments/real_imagery/rows/``:
the shipped recipe over the steps 20 quiet CPU-minutes reach (satellite only 2,304, SD + satellite 2,068), one
thread each; (d) is also scored on its own world's validation split), (a)'s checkpoints predict the Miami frames
with their own ``[predict]`` settings, the SD heuristic predicts them, and one line per model and world prints
DET_l, TOP_ll and AP@1 m. The SD here is derived from the tiles' lanes (labelled simulated), not OSM.

    .venv/bin/python -m experiments.real_imagery.tiles_training [--seeds 0] [--jobs 2] [--every 4] [--skip-train] \
        [--worlds sim_rs real mix ft]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from experiments.dataset_view import view_manifest
from experiments.run import main as run_main
from experiments.smart_cli import smart
from experiments.table import eval_line
from experiments.worlds import World, build_world, validation_gt

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
TILES = ROOT / "out/real_tiles/by_tile"
HELDOUT = ROOT / "out/heldout"
OUT = ROOT / "out/real_train"
# (d): world 11 again (its layout, scenarios and OSM), rendered with the real_stats style (aerial_renderer)
SIM_REAL_STATS = World("sim_rs", 11, 1600, 1200, rewrite_osm=True, render_style="real_stats")


def _manifest(src: Path) -> dict:
    return json.loads((src / "manifest.json").read_text())


def _frames_by_shard(ds: Path) -> dict[str, list[str]]:
    import pyarrow.parquet as pq

    return {
        s["path"]: pq.read_table(ds / s["path"], columns=["frame_id"]).column(0).to_pylist()
        for s in _manifest(ds)["shards"]
    }


def view(dst: Path, parts: list[tuple[Path, set[str]]], splits: dict[str, list[str]], name: str) -> None:
    """A dataset folder ``dst`` whose shards are symlinks to the shards of ``parts`` that hold any of the frames
    named, with one manifest and ``splits``; rewritten each time (it holds nothing else)."""
    (dst / "shards").mkdir(parents=True, exist_ok=True)
    for old in (dst / "shards").iterdir():
        old.unlink()
    shards, first = [], None
    for k, (src, wanted) in enumerate(parts):
        m = _manifest(src)
        first = first or m
        for s, ids in _frames_by_shard(src).items():
            if not wanted.intersection(ids):
                continue
            link = dst / "shards" / f"p{k}-{Path(s).name}"
            link.symlink_to(os.path.relpath((src / s).resolve(), link.parent))
            entry = next(e for e in m["shards"] if e["path"] == s)
            shards.append({**entry, "path": f"shards/{link.name}"})
    assert first is not None
    frames = sum(len(v) for v in splits.values())
    note = "a view over other datasets' shards (experiments/real_imagery/tiles_training.py)"
    manifest = view_manifest(first, name, shards, frames, [str(p) for p, _ in parts], note)
    (dst / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    (dst / "splits.json").write_text(json.dumps({"train": [], "val": [], **splits}) + "\n")


def make_worlds(every: int) -> None:
    tile_splits = json.loads((TILES / "splits.json").read_text())
    real_train, miami = tile_splits["train"], sorted(tile_splits["val"])
    sim = HELDOUT / "tune11" / "ds"
    sim_train = json.loads((sim / "splits.json").read_text())["train"]
    view(OUT / "real" / "ds", [(TILES, set(real_train))], {"train": real_train}, "real_tiles_train")
    view(
        OUT / "mix" / "ds",
        [(sim, set(sim_train)), (TILES, set(real_train))],
        {"train": sim_train + real_train},
        "tune11_and_real_tiles_train",
    )
    (OUT / "mix" / "ds" / "registration.json").write_text((sim / "registration.json").read_text())
    ft = OUT / "ft"  # (e): the real tiles again, trained from the world-11 models' weights (rows sat_ft / both_ft)
    if not ft.is_symlink():
        ft.symlink_to("real")
    val = miami[::every]
    view(OUT / "miami" / "ds", [(TILES, set(val))], {"val": val}, "real_tiles_miami_val")
    validation_gt(OUT / "miami")
    registered = OUT / "miami_reg"  # the labels' offset to their imagery, estimated on the scored frames themselves
    view(registered / "ds", [(TILES, set(val))], {"val": val}, "real_tiles_miami_val_registered")
    smart(["dataset", "register", registered / "ds"], registered / "register.log")
    validation_gt(registered)
    print(
        f"real: {len(real_train)} train frames; mix: {len(sim_train)} simulated + {len(real_train)} real; "
        f"miami: {len(val)} of {len(miami)} val frames (every {every}th)",
        flush=True,
    )


def score_run(run: Path, tag: str) -> None:
    """(a): a simulated-world checkpoint predicts the Miami frames (its own [predict] settings)."""
    folder = OUT / "miami"
    pred, scores = folder / f"pred_{tag}.json", folder / f"eval_{tag}.json"
    log = OUT / f"predict_{tag}.log"
    if not scores.is_file():
        smart(
            ["predict", run, "--data", folder / "ds", "--split", "val", "--out", pred, "--workers", 0, "--no-progress"],
            log,
            threads=1,
        )
        smart(["eval", "--gt", folder / "gt_val.json", "--pred", pred, "--json"], log, stdout=scores)
    print(f"{tag} on miami: {eval_line(scores)}", flush=True)


def heuristic() -> None:
    folder = OUT / "miami"
    scores = folder / "eval_sd_heuristic.json"
    if not scores.is_file():
        pred = folder / "pred_sd_heuristic.json"
        smart(["baseline", "sd", folder / "ds", "--split", "val", "--out", pred], folder / "build.log")
        smart(["eval", "--gt", folder / "gt_val.json", "--pred", pred, "--json"], folder / "build.log", stdout=scores)
    print(f"SD heuristic on miami: {eval_line(scores)}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--every", type=int, default=4, help="every n-th Miami frame is scored (default 4)")
    ap.add_argument(
        "--minutes", type=float, default=0.0, help="a CPU budget on top of the rows' fixed steps (default 0: none)"
    )
    ap.add_argument("--skip-train", action="store_true", help="score what exists only")
    ap.add_argument("--no-setup", action="store_true", help="the worlds are made: train only (a second process)")
    ap.add_argument("--worlds", nargs="+", default=["sim_rs", "real", "mix"], help="the training worlds, in order")
    args = ap.parse_args()
    if not args.no_setup:
        build_world(OUT, SIM_REAL_STATS)
        make_worlds(args.every)
        heuristic()
    for seed in args.seeds:
        for modality in ("sat", "both") if not args.no_setup else ():
            run = HELDOUT / f"run_{modality}_s{seed}"
            if (run / "last.pt").is_file():
                score_run(run, f"{modality}_sim_s{seed}")
        if args.skip_train:
            continue
        for world in args.worlds:
            modalities = ("sat",) if world == "sim_rs" else ("sat", "both")  # (d): the renderer acts on pixels
            rows = [str(HERE / "rows" / f"{m}_{world}.toml") for m in modalities]
            common = ["--seed", str(seed), "--minutes", str(args.minutes), "--jobs", str(args.jobs)]
            scored = ["miami", "sim_rs"] if world == "sim_rs" else ["miami"]
            run_main([*rows, "--world", world, "--eval-worlds", *scored, "--out", str(OUT), *common])


if __name__ == "__main__":
    main()
