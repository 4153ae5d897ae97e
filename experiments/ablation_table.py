"""Markdown rows of the ablation from the folders of experiments/ablation_pieces.sh (and eval_real_sample.sh):
one row per evaluated run, with its steps, training wall time, DET_l, the per-threshold APs and TOP_ll. Rows named
``<row>_conn`` (experiments/connectors_rows.sh: the same run predicted with junction connectors) show their run's
steps and wall time.

    python experiments/ablation_table.py out/pieces out/seed23 [--real out/real_sample]
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path


def run_facts(folder: Path, name: str) -> tuple[str, str]:
    metrics = folder / f"run_{name}" / "metrics.jsonl"
    steps = "—"
    if metrics.is_file():
        rows = [json.loads(line) for line in metrics.read_text().splitlines() if line.strip()]
        done = [r["step"] for r in rows if "step" in r]  # the last line says where the budget stopped it
        steps = f"{max(done):,}" if done else "—"
    wall = "—"
    log = folder / f"train_{name}.log"
    if log.is_file():
        m = re.search(r"([\d.]+) s wall", log.read_text())
        wall = f"{float(m.group(1)) / 60:.1f} min" if m else "—"
    return steps, wall


def row(label: str, evaluation: Path, steps: str, wall: str) -> str:
    d = json.loads(evaluation.read_text())
    t = d["DET_l_per_threshold"]
    aps = " / ".join(f"{t[k]:.3f}" for k in ("1.0", "2.0", "3.0"))
    return f"| {label} | {steps} | {wall} | {d['DET_l']:.4f} | {aps} | {d['TOP_ll']:.4f} | {d['n_frames']} |"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs="*", type=Path)
    ap.add_argument("--real", type=Path, help="folder of experiments/eval_real_sample.sh")
    args = ap.parse_args()
    print("| folder / row | steps | training wall | DET_l | AP@1 / 2 / 3 m | TOP_ll | frames |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for folder in args.folders:
        for ev in sorted(folder.glob("eval_*.json")):
            name = ev.stem.removeprefix("eval_")
            run = name if (folder / f"run_{name}").is_dir() else name.removesuffix("_conn")
            print(row(f"{folder.name} / {name}", ev, *run_facts(folder, run)))
    if args.real:
        for ev in sorted(args.real.glob("eval_*.json")):
            print(row(f"real sample / {ev.stem.removeprefix('eval_')}", ev, "—", "—"))


if __name__ == "__main__":
    main()
