"""The README's real-sample table (issue 13): runs of experiments/ablation_pieces.sh evaluated without retraining on
the real sample by experiments/eval_real_sample.sh, beside the SD-only heuristic on the same 176 frames.

    python experiments/real_sample_table.py out/real_sample osm11/run_sat_cls4 osm11/run_both_cls4_s1 …
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

LABELS = {"sat": "satellite only", "both": "SD + satellite", "sd": "SD only", "sdf": "SD only"}


def line(label: str, world: str, seed: str, d: dict) -> str:
    t = d["DET_l_per_threshold"]
    aps = " / ".join(f"{t[k]:.3f}" for k in ("1.0", "2.0", "3.0"))
    return f"| {world} | {label} | {seed} | {d['DET_l']:.4f} | {aps} | {d['TOP_ll']:.4f} |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the folder of experiments/eval_real_sample.sh")
    ap.add_argument("runs", nargs="+", help="WORLD_FOLDER/run_ROW[_sN], as eval_real_sample.sh named them")
    args = ap.parse_args()
    print("| trained on world | model | seed | DET_l | AP@1 / 2 / 3 m | TOP_ll |")
    print("| --- " * 6 + "|")
    print(line("SD-only heuristic baseline", "—", "—", json.loads((args.out / "eval_sd_baseline.json").read_text())))
    for run in args.runs:
        folder, name = run.split("/")
        row, seed = re.fullmatch(r"run_(.+?)(?:_s(\d+))?", name).groups(default="0")
        label = LABELS.get(row.split("_")[0], row) + (", score loss × 4" if "cls4" in row else "")
        path = args.out / f"eval_{folder}_{name}.json"
        if not path.is_file():
            raise SystemExit(f"{path}: missing; run experiments/eval_real_sample.sh {args.out} out/{run}")
        print(line(label, folder.removeprefix("osm"), seed, json.loads(path.read_text())))


if __name__ == "__main__":
    main()
