"""The real sample scored with and without imagery registration (issue 30): models trained on a simulated world,
predicting the real sample's frames (real AV2 maps and OSM, imagery rendered over them 1.88 m off).

    python -m experiments.real_sample_registration DS RUN… [--out OUT]

DS is a build of pipelines/sample.toml (every frame is scored: the runs never saw the sample). Conditions:

* ``none``: no registration.json (each crop as stored);
* ``estimated``: ``smart dataset register DS`` on every frame; a city it cannot determine is read as stored;
* ``true``: registration.json with the offset the sample's imagery was drawn with (``cache/sim_imagery/*/
  imagery.json``, ``georegistration_offset_m``; the same in every city), method "given".

Per condition and run: ``smart predict`` → ``smart eval`` (also per city); the SD heuristic beside them. A markdown
table of DET_l / TOP_ll (AP@1 m) goes to stdout; files under OUT (default DS/../realgap_scores).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .smart_cli import smart
from .table import THRESHOLDS_M

SAMPLE_OFFSET_M = (-1.553, -1.066)  # cache/sim_imagery/*/imagery.json: georegistration_offset_m of every city


def write_registration(ds: Path, condition: str, out: Path) -> None:
    reg = ds / "registration.json"
    reg.unlink(missing_ok=True)
    if condition == "none":
        return
    smart(["dataset", "register", ds], out / "register.log")
    if condition == "true":
        doc = json.loads(reg.read_text())
        for area in doc["areas"]:
            area.update(offset_m=list(SAMPLE_OFFSET_M), method="given", note="the offset the imagery was drawn with")
        tmp = ds / ".tmp-registration.json"
        tmp.write_text(json.dumps(doc, indent=1))
        tmp.replace(reg)


def scores(path: Path) -> str:
    d = json.loads(path.read_text())
    return f"{d['DET_l']:.4f} / {d['TOP_ll']:.4f} ({d['DET_l_per_threshold'][THRESHOLDS_M[0]]:.3f})"


def main(argv: list[str] | None = None) -> int:
    prog = "python -m experiments.real_sample_registration"
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    ap.add_argument("ds", type=Path)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    out = args.out or args.ds.parent / "realgap_scores"
    out.mkdir(parents=True, exist_ok=True)
    log = out / "steps.log"
    gt, heuristic = out / "gt.json", out / "pred_sd_heuristic.json"
    smart(["dataset", "gt", args.ds, "--out", gt], log)
    smart(["baseline", "sd", args.ds, "--out", heuristic], log)
    smart(["eval", "--gt", gt, "--pred", heuristic, "--json"], log, stdout=out / "eval_sd_heuristic.json")
    rows = [f"| SD heuristic | {scores(out / 'eval_sd_heuristic.json')} | | |"]
    for run in args.runs:
        cells = []
        for condition in ("none", "estimated", "true"):
            write_registration(args.ds, condition, out)
            pred, ev = out / f"pred_{run.name}_{condition}.json", out / f"eval_{run.name}_{condition}.json"
            smart(["predict", run, "--data", args.ds, "--out", pred, "--no-progress"], log, threads=1)
            smart(["eval", "--gt", gt, "--pred", pred, "--json"], log, stdout=ev)
            cells.append(scores(ev))
        rows.append(f"| {run.name} | " + " | ".join(cells) + " |")
    write_registration(args.ds, "estimated", out)  # what the data step leaves
    print("| run | no registration | estimated (`smart dataset register`) | true offset |")
    print("| --- | --- | --- | --- |")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
