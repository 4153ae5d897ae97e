"""Issue 13's done-when, checked per (world, seed): is the paper's order SD + satellite > satellite only > SD only >
SD-only heuristic held on DET_l and on TOP_ll, and do both satellite models reach AP@1 m above 1/11? Scores with
junction connectors + border snap (`experiments/axis_snap_rows.sh post`; ``--plain``: the models' own predictions),
the heuristic as it is. After each world's seeds, a row "mean" checks the order on the mean over those seeds with
every run. A seed whose SD only was not trained is checked over the other three (marked, and left out of the mean).

    python experiments/order_check.py out/osm11 out/osm23 [--sat sat_reg] [--both both_regf] [--sd sd] [--plain]
        [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from axis_table import scores

ONE_ELEVENTH = 1 / 11


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs="+", type=Path, help="folders of experiments/ablation_pieces.sh, one per world")
    ap.add_argument("--sd", default="sd")
    ap.add_argument("--sat", default="sat_reg")
    ap.add_argument("--both", default="both_regf")
    ap.add_argument("--plain", action="store_true", help="without connectors and border snap")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1], help="training seeds (runs <row>_sN, N > 0)")
    args = ap.parse_args()
    print(
        "| world | seed | heuristic | SD only | satellite only | SD + satellite | order on DET_l | order on TOP_ll "
        "| AP@1 m sat / both > 1/11 |"
    )
    print("| --- " * 9 + "|")
    post = "" if args.plain else "_conn_snap"
    for folder in args.folders:
        world = folder.name.removeprefix("osm")
        seen = []
        for seed in args.seeds:
            suffix = f"_s{seed}" if seed else ""
            runs = [scores(folder / "eval_sd_baseline.json")] + [
                scores(folder / f"eval_{r}{suffix}{post}.json") for r in (args.sd, args.sat, args.both)
            ]
            if any(r is None for i, r in enumerate(runs) if i != 1):
                print(f"| {world} | {seed} | (a run is missing) |")
                continue
            det = [r["DET_l"] if r else None for r in runs]
            top = [r["TOP_ll"] if r else None for r in runs]
            ap1 = [runs[i]["DET_l_per_threshold"]["1.0"] for i in (2, 3)]
            if runs[1] is not None:
                seen.append((det, top, ap1))
            print(row(world, str(seed), det, top, ap1))
        if len(seen) > 1:
            mean = [[sum(x[k][i] for x in seen) / len(seen) for i in range(len(seen[0][k]))] for k in range(3)]
            print(row(world, f"mean of {len(seen)}", *mean))


def row(world: str, seed: str, det: list, top: list, ap1: list[float]) -> str:
    """One table row; a ``None`` (SD only not trained) shows as "—" and the order is checked over the others."""
    cells = " | ".join("—" if d is None else f"{d:.4f} / {t:.4f}" for d, t in zip(det, top))
    chains = [[x for x in v if x is not None] for v in (det, top)]
    held = [all(v[i] < v[i + 1] for i in range(len(v) - 1)) for v in chains]
    mark = "" if None not in det else " (without SD only)"
    ok = [("yes" if h else "no") + mark for h in held]
    a = "yes" if min(ap1) > ONE_ELEVENTH else "no"
    return f"| {world} | {seed} | {cells} | {ok[0]} | {ok[1]} | {a} ({ap1[0]:.3f} / {ap1[1]:.3f}) |"


if __name__ == "__main__":
    main()
