"""The worlds of the held-out experiment (issue 29): one tuning world and three test worlds, simulated.

World 11 is the tuning world every piece of the recipe was chosen on (1.6 km, 1,200 scenarios, its OSM rewritten
with the real_sample profile as the issue-13 rows used it); world 12 (1.2 km, 700 scenarios, real_sample OSM from the
start) was added as a second tuning world on 2026-12-24, for choices about the SD input (world 11 alone has one OSM
quality). The test worlds (seeds 101-103, other sizes,
real_sample OSM from the start, as a new user makes them) were never used to choose anything. Each world folder
OUT/<name>/ holds world/, its dataset ds/ with a geo-disjoint split (400 m cells, 25 % val) and its imagery
registration on the training split (``smart dataset register``), the validation ground
truth gt_val.json and the SD heuristic's scores eval_sd_heuristic.json. What exists already is kept.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from .smart_cli import smart


class World(NamedTuple):
    name: str
    seed: int
    size_m: int
    scenarios: int
    rewrite_osm: bool = False  # light OSM first, then rewritten with real_sample (world 11, as the ablations made it)
    render_style: str = "clean"  # smart sim city --render-style


WORLDS = (
    World("tune11", 11, 1600, 1200, rewrite_osm=True),
    World("tune12", 12, 1200, 700),
    World("tune13", 13, 1000, 500),
    World("tune14", 14, 1000, 500),
    World("test101", 101, 1200, 600),
    World("test102", 102, 1400, 800),
    World("test103", 103, 1000, 500),
)


def build_world(out: Path, world: World) -> None:
    folder = out / world.name
    folder.mkdir(parents=True, exist_ok=True)
    log, ds = folder / "build.log", folder / "ds"
    if not (folder / "world" / "world.json").is_file():
        city = ["sim", "city", "--seed", world.seed, "--size-m", world.size_m, "--scenarios", world.scenarios]
        city += ["--render-style", world.render_style]
        if world.rewrite_osm:  # the tuning world as the ablations made it: light OSM, then rewritten
            smart([*city, "--out", folder / "world"], log)
            smart(["sim", "osm", folder / "world", "--osm-profile", "real_sample"], log)
        else:
            smart([*city, "--osm-profile", "real_sample", "--out", folder / "world"], log)
    if not (ds / "manifest.json").is_file():
        smart(
            ["dataset", "build", "pipeline.toml", "--out", ds.resolve(), "--no-preview", "--workers", 2],
            log,
            cwd=folder / "world",
        )
    if not (ds / "splits.json").is_file():
        split = ["dataset", "split", ds, "--geo-disjoint", "--cell-m", 400, "--val", 0.25, "--out", ds / "splits.json"]
        smart(split, log, stdout=folder / "split_report.json")
    if not (ds / "registration.json").is_file():  # the imagery offset, on the training split (readers apply it)
        smart(["dataset", "register", ds, "--split", "train"], log, stdout=folder / "registration_report.txt")
    validation_gt(folder)
    smart(["baseline", "sd", ds, "--split", "val", "--out", folder / "pred_sd_heuristic.json"], log)
    evaluate = ["eval", "--gt", folder / "gt_val.json", "--pred", folder / "pred_sd_heuristic.json", "--json"]
    smart(evaluate, log, stdout=folder / "eval_sd_heuristic.json")


def validation_gt(folder: Path) -> Path:
    """OUT/<world>/gt_val.json: the validation split's ground truth of the world's dataset (written when missing)."""
    gt = folder / "gt_val.json"
    if not gt.is_file():
        smart(["dataset", "gt", folder / "ds", "--split", "val", "--out", gt], folder / "build.log")
    return gt


def world_folders(out: Path) -> list[Path]:
    """The worlds of OUT: every folder holding a dataset with a split (ds/splits.json), by name."""
    return sorted(p.parent.parent for p in out.glob("*/ds/splits.json"))
