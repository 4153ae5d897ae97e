"""The README's rows for imagery registration (issue 13): for worlds 11 and 23 (their `real_sample` OSM folders) and
the training seeds 0–3 that were trained, the heuristic, SD only, and the satellite models with axis tracing without
(`*_axis`) and with (`*_reg`) registration, plain and with junction connectors + border snap
(experiments/axis_snap_rows.sh post); with ``--fields``, the same runs predicted with field refine / field rescore
(experiments/field_rows.sh).

    python experiments/registration_table.py out/osm11 out/osm23 [--fields]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ablation_table import run_facts
from axis_table import scores

ROWS = [  # (label, run name, registration)
    ("SD-only heuristic baseline", "sd_baseline", "—"),
    ("SMART, SD only", "sd", "—"),
    ("SMART, SD only, compact SD field", "sdf", "—"),
    ("SMART, SD only, compact SD field, score loss × 4", "sdf_cls4", "—"),
    ("SMART, satellite only", "sat_axis", "off"),
    ("SMART, satellite only", "sat_reg", "on"),
    ("SMART, satellite only, quality scale 1 m", "sat_q1", "on"),
    ("SMART, satellite only, score loss × 4", "sat_cls4", "on"),
    ("SMART, SD + satellite", "both_axis", "off"),
    ("SMART, SD + satellite", "both_reg", "on"),
    ("SMART, SD + satellite, 48 traced slots", "both_reg48", "on"),
    ("SMART, SD + satellite, compact SD field", "both_regf", "on"),
    ("SMART, SD + satellite, compact SD field, quality scale 1 m", "both_q1", "on"),
    ("SMART, SD + satellite, compact SD field, score loss × 4", "both_cls4", "on"),
    ("SMART, SD + satellite, no SD proposal slots", "both_reg0", "on"),
    ("SMART, SD + satellite, SD proposals fill the gaps (1.5 m)", "both_gap", "on"),
]
FIELD_VARIANTS = [("", "—"), ("_frefine", "refine"), ("_frescore", "rescore 0.5")]


def cells(d: dict) -> str:
    t = d["DET_l_per_threshold"]
    return f"{d['DET_l']:.4f} | " + " / ".join(f"{t[k]:.3f}" for k in ("1.0", "2.0", "3.0")) + f" | {d['TOP_ll']:.4f}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs=2, type=Path, help="the world-11 and world-23 folders")
    ap.add_argument("--fields", action="store_true", help="the field refine / rescore rows instead")
    args = ap.parse_args()
    head = "| world | model | seed | registration | steps | training wall |"
    if args.fields:
        print(
            head.replace(
                "training wall |",
                "training wall | fields | DET_l | AP@1 / 2 / 3 m | TOP_ll | conn + snap: DET_l / AP@1 m / TOP_ll |",
            )
        )
        print("| --- " * 11 + "|")
    else:
        print(head + " DET_l | AP@1 / 2 / 3 m | TOP_ll | conn + snap: DET_l / AP@1 m / TOP_ll |")
        print("| --- " * 10 + "|")
    for world, folder in zip((11, 23), args.folders):
        for seed in (0, 1, 2, 3):
            for label, name, reg in ROWS:
                if name == "sd_baseline" and seed:
                    continue
                run = name + (f"_s{seed}" if seed else "") if name != "sd_baseline" else name
                facts = run_facts(folder, run) if name != "sd_baseline" else ("—", "—")
                variants = FIELD_VARIANTS if args.fields and name.startswith(("sat", "both")) else [("", "—")]
                if args.fields and not name.startswith(("sat", "both")):
                    continue
                for suffix, what in variants:
                    base = scores(folder / f"eval_{run}{suffix}.json")
                    if base is None:
                        continue
                    snap = scores(folder / f"eval_{run}{suffix}_conn_snap.json")
                    s = (
                        f"{snap['DET_l']:.4f} / {snap['DET_l_per_threshold']['1.0']:.3f} / {snap['TOP_ll']:.4f}"
                        if snap
                        else "—"
                    )
                    shown_seed = "—" if name == "sd_baseline" else seed
                    lead = f"| {world} | {label} | {shown_seed} | {reg} | {facts[0]} | {facts[1]} |"
                    mid = f" {what} |" if args.fields else ""
                    print(f"{lead}{mid} {cells(base)} | {s} |")


if __name__ == "__main__":
    main()
