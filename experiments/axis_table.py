"""The README's rows for axis tracing and border snap (issue 13): for worlds 11 and 23 (their `real_sample` OSM
folders of experiments/osm_real_rows.sh) and both training seeds, every model plain, with junction connectors, and
with connectors + border snap (experiments/axis_snap_rows.sh); steps and training wall time from the run folders.

    python experiments/axis_table.py out/osm11 out/osm23 --sat-runs out/pieces out/seed23
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ablation_table import run_facts

ROWS = [  # (label, row name, trace_axis)
    ("SD-only heuristic baseline", "sd_baseline", "—"),
    ("SMART, SD only", "sd", "—"),
    ("SMART, satellite only", "sat_prop", "off"),
    ("SMART, satellite only", "sat_prop_paxis", "predict"),
    ("SMART, satellite only", "sat_axis", "train + predict"),
    ("SMART, SD + satellite", "both_prop", "off"),
    ("SMART, SD + satellite", "both_prop_paxis", "predict"),
    ("SMART, SD + satellite", "both_axis", "train + predict"),
]


def scores(path: Path) -> dict | None:
    """An evaluation's JSON, or None when it is missing or still being written."""
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs=2, type=Path, help="the world-11 and world-23 folders")
    ap.add_argument("--sat-runs", nargs=2, type=Path, help="where the satellite-only runs without axis were trained")
    args = ap.parse_args()
    print(
        "| world | model | seed | trace_axis | steps | training wall | DET_l | AP@1 / 2 / 3 m | TOP_ll "
        "| conn: DET_l / TOP_ll | conn + snap: DET_l / AP@1 m / TOP_ll |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for world, folder, sat_runs in zip((11, 23), args.folders, args.sat_runs):
        for seed in (0, 1):
            for label, name, axis in ROWS:
                if name == "sd_baseline" and seed:
                    continue
                run = name.removesuffix("_paxis") + ("_s1" if seed else "")  # the training run behind the row
                row = run + name.removeprefix(name.removesuffix("_paxis"))
                base = scores(folder / f"eval_{row}.json")
                if base is None:
                    continue
                where = sat_runs if run.startswith("sat_prop") else folder
                steps, wall = run_facts(where, run) if name != "sd_baseline" else ("—", "—")
                t = base["DET_l_per_threshold"]
                aps = " / ".join(f"{t[k]:.3f}" for k in ("1.0", "2.0", "3.0"))
                conn, snap = scores(folder / f"eval_{row}_conn.json"), scores(folder / f"eval_{row}_conn_snap.json")
                c = f"{conn['DET_l']:.4f} / {conn['TOP_ll']:.4f}" if conn else "—"
                s = (
                    f"{snap['DET_l']:.4f} / {snap['DET_l_per_threshold']['1.0']:.3f} / {snap['TOP_ll']:.4f}"
                    if snap
                    else "—"
                )
                print(
                    f"| {world} | {label} | {'—' if name == 'sd_baseline' else seed} | {axis} | {steps} | {wall} "
                    f"| {base['DET_l']:.4f} | {aps} | {base['TOP_ll']:.4f} | {c} | {s} |"
                )


if __name__ == "__main__":
    main()
