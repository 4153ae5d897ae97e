"""Experiment 1 of issue 35: trained runs on the real sample's Miami scenario with real vs rendered imagery.

For every dataset (default: ``out/real_imagery/miami_real``, ``miami_real_registered`` when built, and
``miami_rendered``; see ``miami_build.py``) and every run folder given, it runs

    smart dataset gt DS --out WORK/<ds>/gt.json                   (once per dataset)
    smart baseline sd DS --out WORK/<ds>/sd.json                   (the SD heuristic, once per dataset)
    smart predict RUN --data DS --out WORK/<ds>/<run>.npz          (the run's own [predict] settings, no calibration)
    smart eval --gt WORK/<ds>/gt.json --pred … --json

and prints one markdown table: DET_l, TOP_ll and AP@1 m (``DET_l_per_threshold["1.0"]``) per (model, dataset).
Predictions are kept and reused (``--force`` redoes them); every frame of each dataset is evaluated (no split).

    .venv/bin/python experiments/real_imagery/miami_eval.py RUN [RUN …] [--data DS …] [--work DIR] \
        [--device cpu] [--label RUN=NAME …] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMART = str(ROOT / ".venv/bin/smart")
DEFAULT_DATA = ["miami_real", "miami_real_registered", "miami_rendered"]


def run(cmd: list[str], capture: bool = False) -> str:
    print("$ " + " ".join(cmd), file=sys.stderr)
    p = subprocess.run(cmd, cwd=ROOT, text=True, capture_output=True)
    if p.returncode != 0:
        sys.stderr.write(p.stdout[-4000:] + p.stderr[-4000:])
        raise SystemExit(f"failed ({p.returncode}): {' '.join(cmd)}")
    return p.stdout if capture else ""


def evaluate(gt: Path, pred: Path) -> dict:
    out = run([SMART, "eval", "--gt", str(gt), "--pred", str(pred), "--json"], capture=True)
    line = next(ln for ln in reversed(out.strip().splitlines()) if ln.startswith("{"))
    r = json.loads(line)
    return {
        "DET_l": float(r["DET_l"]),
        "TOP_ll": float(r["TOP_ll"]),
        "AP_1m": float(r["DET_l_per_threshold"]["1.0"]),
        "n_frames": int(r["n_frames"]),
        "n_gt": int(r["n_gt"]),
        "n_pred": int(r["n_pred"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="*", type=Path, help="run folders (or checkpoints) to predict with")
    ap.add_argument("--data", nargs="+", type=Path, help="dataset folders (default: the Miami ones that exist)")
    ap.add_argument("--work", type=Path, default=ROOT / "out/real_imagery/miami_eval")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--label", action="append", default=[], help="RUN=NAME: the name of a run in the table")
    ap.add_argument("--force", action="store_true", help="redo predictions and ground truth")
    ap.add_argument("--json", type=Path, help="also write the results as JSON here")
    args = ap.parse_args()
    data = args.data or [
        p for p in (ROOT / "out/real_imagery" / d for d in DEFAULT_DATA) if (p / "manifest.json").exists()
    ]
    if not data:
        raise SystemExit("no dataset: build them first (experiments/real_imagery/miami_build.py)")
    labels = dict(s.split("=", 1) for s in args.label)
    results: list[dict] = []
    for ds in data:
        w = args.work / ds.name
        w.mkdir(parents=True, exist_ok=True)
        gt, sd = w / "gt.json", w / "sd.json"
        if args.force or not gt.exists():
            run([SMART, "dataset", "gt", str(ds), "--out", str(gt)])
        if args.force or not sd.exists():
            run([SMART, "baseline", "sd", str(ds), "--out", str(sd)])
        results.append({"model": "SD heuristic", "dataset": ds.name, **evaluate(gt, sd)})
        for r in args.runs:
            name = labels.get(str(r), r.name if r.is_dir() else f"{r.parent.name}/{r.stem}")
            pred = w / f"{name.replace('/', '_')}.npz"
            if args.force or not pred.exists():
                cmd = [SMART, "predict", str(r), "--data", str(ds), "--out", str(pred), "--device", args.device]
                run([*cmd, "--workers", str(args.workers), "--no-progress"])
            results.append({"model": name, "dataset": ds.name, **evaluate(gt, pred)})
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    names = [d.name for d in data]
    models = list(dict.fromkeys(r["model"] for r in results))
    by = {(r["model"], r["dataset"]): r for r in results}
    head = "| model | " + " | ".join(f"{n} DET_l | TOP_ll | AP@1 m" for n in names) + " |"
    print(f"\n{len(data)} datasets: " + ", ".join(f"{n} ({by[(models[0], n)]['n_frames']} frames)" for n in names))
    print(head)
    print("|" + " --- |" * (1 + 3 * len(names)))
    for m in models:
        cells = []
        for n in names:
            r = by[(m, n)]
            cells += [f"{r['DET_l']:.3f}", f"{r['TOP_ll']:.3f}", f"{r['AP_1m']:.3f}"]
        print(f"| {m} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
