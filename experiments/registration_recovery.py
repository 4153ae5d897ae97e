"""Does ``smart dataset register`` recover the imagery offset? Drawn vs estimated, on simulated worlds and on the real
sample's four cities (rendered imagery drawn a known offset off the real AV2 maps).

* Worlds: ``smart sim city --seed K --size-m 800 --scenarios 24`` (each draws its imagery offset from the seed,
  0–2 m, ``sim.imagery.offset_for_seed``; the truth is ``world.json``'s ``imagery.georegistration_offset_m``), built
  with the world's own pipeline (0.5 Hz, 144 frames), registered on every frame.
* Real sample: ``pipelines/sample.toml`` (176 frames: 110 ATX from five scenarios, 22 each for MIA, PAO, PIT from
  one drive); the truth per city is ``georegistration_offset_m`` of its rendered imagery
  (``cache/sim_imagery/<city>-*/imagery.json``: east −1.553, north −1.066 m).

    python -m experiments.registration_recovery OUT [--seeds 9 10 11 12 15 19] [--frames 400]

Prints a Markdown table (and writes OUT/registration_recovery.json): area, drawn offset, estimate, error, frames
used, peak sharpness, halves disagreement, bootstrap spread, and the reason where no offset was given. What exists
under OUT already is kept.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .smart_cli import smart

ROOT = Path(__file__).resolve().parents[1]
SEEDS = (9, 10, 11, 12, 15, 19)
SIZE_M, SCENARIOS = 800, 24


def world_dataset(out: Path, seed: int) -> tuple[Path, dict[str, tuple[float, float]]]:
    """OUT/w<seed>/ds (built when missing) and the offset its world drew, for city SIM."""
    folder = out / f"w{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / "build.log"
    world = folder / "world"
    if not (world / "world.json").is_file():
        smart(["sim", "city", "--seed", seed, "--size-m", SIZE_M, "--scenarios", SCENARIOS, "--out", world], log)
    ds = folder / "ds"
    if not (ds / "manifest.json").is_file():
        build = ["dataset", "build", "pipeline.toml", "--out", ds.resolve(), "--no-preview", "--workers", 1]
        smart(build, log, cwd=world)
    drawn = json.loads((world / "world.json").read_text())["imagery"]["georegistration_offset_m"]
    return ds, {"SIM": (float(drawn[0]), float(drawn[1]))}


def sample_dataset(out: Path) -> tuple[Path, dict[str, tuple[float, float]]]:
    """OUT/sample (the embedded pipeline, built when missing) and each city's drawn offset (its imagery.json)."""
    ds = out / "sample"
    if not (ds / "manifest.json").is_file():
        smart(
            ["dataset", "build", ROOT / "pipelines" / "sample.toml", "--out", ds, "--no-preview", "--workers", 1],
            out / "sample.log",
        )
    drawn = {}
    for meta in sorted((ROOT / "cache" / "sim_imagery").glob("*/imagery.json")):
        info = json.loads(meta.read_text())
        if info.get("city") and info.get("georegistration_offset_m"):
            drawn[info["city"]] = (
                float(info["georegistration_offset_m"][0]),
                float(info["georegistration_offset_m"][1]),
            )
    return ds, drawn


def register(ds: Path, frames: int, log: Path) -> list[dict]:
    report = ds / "registration_report.json"
    smart(["dataset", "register", ds, "--frames", frames, "--json"], log, stdout=report)
    return list(json.loads(report.read_text())["areas"])


def table_rows(name: str, areas: list[dict], drawn: dict[str, tuple[float, float]]) -> list[dict]:
    out = []
    for a in areas:
        truth = drawn.get(a["city"])
        est = a["offset_m"]
        err = math.dist(est, truth) if est is not None and truth is not None else None
        out.append({"dataset": name, **a, "drawn_m": truth, "error_m": err})
    return out


def markdown(rows: list[dict]) -> str:
    lines = [
        "| area | drawn e, n (m) | estimated e, n (m) | error (m) | frames | sharpness | halves (m) | bootstrap (m) |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        drawn = "—" if r["drawn_m"] is None else f"{r['drawn_m'][0]:+.3f}, {r['drawn_m'][1]:+.3f}"
        if r["offset_m"] is None:
            est, err = f"none: {r['note'].split(';')[0].split(' (')[0]}", "—"
        else:
            est, err = f"{r['offset_m'][0]:+.3f}, {r['offset_m'][1]:+.3f}", f"{r['error_m']:.2f}"
        lines.append(
            f"| {r['dataset']} {r['city']} | {drawn} | {est} | {err} | {r['n_frames']} | {r['peak_sharpness']:.2f} "
            f"| {r['halves_m']:.2f} | {r['bootstrap_m']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="folder for the worlds, datasets and the table")
    ap.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS))
    ap.add_argument("--frames", type=int, default=400, help="frames per area (smart dataset register --frames)")
    ap.add_argument("--no-sample", action="store_true", help="worlds only")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:
        ds, drawn = world_dataset(args.out, seed)
        rows += table_rows(f"world {seed}", register(ds, args.frames, args.out / f"w{seed}" / "build.log"), drawn)
    if not args.no_sample:
        ds, drawn = sample_dataset(args.out)
        rows += table_rows("sample", register(ds, args.frames, args.out / "sample.log"), drawn)
    (args.out / "registration_recovery.json").write_text(json.dumps(rows, indent=1))
    print(markdown(rows))


if __name__ == "__main__":
    main()
