"""The table of experiments/heldout_worlds.sh: the shipped defaults on the tuning world and on held-out test worlds.

    python experiments/heldout_table.py [OUT]        (default out/heldout)

One row per world (tuning worlds first, then test worlds, then the mean over the test worlds): the SD heuristic and
each modality's DET_l / TOP_ll (AP@1 m), averaged over the training seeds found (``eval_<modality>_s<seed>.json``),
and whether the paper's order SD + satellite > satellite only > SD only > heuristic holds on each metric.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

MODELS = ("heuristic", "sd", "sat", "both")
LABEL = {"heuristic": "SD heuristic", "sd": "SD only", "sat": "satellite only", "both": "SD + satellite"}


def scores(world: Path) -> dict[str, dict[str, float]]:
    """model → mean DET_l, TOP_ll, AP@1 m over the seeds present, and the seed count."""
    runs: dict[str, list[dict]] = {}
    for f in sorted(world.glob("eval_*.json")):
        m = re.fullmatch(r"eval_(sd_heuristic|sd|sat|both)(?:_s(\d+))?\.json", f.name)
        if not m:
            continue
        model = "heuristic" if m.group(1) == "sd_heuristic" else m.group(1)
        runs.setdefault(model, []).append(json.loads(f.read_text()))
    out = {}
    for model, rs in runs.items():
        out[model] = {
            "DET_l": sum(r["DET_l"] for r in rs) / len(rs),
            "TOP_ll": sum(r["TOP_ll"] for r in rs) / len(rs),
            "AP1": sum(r["DET_l_per_threshold"]["1.0"] for r in rs) / len(rs),
            "seeds": len(rs),
            "frames": rs[0]["n_frames"],
        }
    return out


def order(row: dict, metric: str) -> str:
    if not all(m in row for m in MODELS):
        return "—"
    v = [row[m][metric] for m in ("both", "sat", "sd", "heuristic")]
    return "yes" if all(a > b for a, b in zip(v, v[1:])) else "no"


def line(name: str, row: dict) -> str:
    cells = [
        f"{row[m]['DET_l']:.4f} / {row[m]['TOP_ll']:.4f}" + (f" ({row[m]['AP1']:.3f})" if m != "heuristic" else "")
        if m in row
        else "—"
        for m in MODELS
    ]
    frames = next((r["frames"] for r in row.values()), 0)
    seeds = max((r["seeds"] for k, r in row.items() if k != "heuristic"), default=0)
    return (
        f"| {name} | {frames} | {seeds} | " + " | ".join(cells) + f" | {order(row, 'DET_l')} | {order(row, 'TOP_ll')} |"
    )


def main(out: str = "out/heldout") -> None:
    root = Path(out)
    worlds = sorted(
        (p for p in root.iterdir() if (p / "gt_val.json").is_file()), key=lambda p: (p.name[:4] != "tune", p.name)
    )
    print("| world | val frames | seeds | " + " | ".join(LABEL[m] for m in MODELS) + " | DET_l order | TOP_ll order |")
    print("| --- | --- | --- | " + " | ".join("---" for _ in MODELS) + " | --- | --- |")
    tests = []
    for w in worlds:
        row = scores(w)
        print(line(w.name, row))
        if w.name.startswith("test"):
            tests.append(row)
    if tests:
        mean = {}
        for m in MODELS:
            rows = [r[m] for r in tests if m in r]
            if len(rows) == len(tests):
                mean[m] = {k: sum(r[k] for r in rows) / len(rows) for k in ("DET_l", "TOP_ll", "AP1")}
                mean[m].update(seeds=min(r["seeds"] for r in rows), frames=sum(r["frames"] for r in rows))
        print(line(f"mean of {len(tests)} test worlds", mean))


if __name__ == "__main__":
    main(*sys.argv[1:])
