"""The tables of a runner folder (``python -m experiments.run``): every row on every world, then the defaults.

    python -m experiments.table [OUT] [--real FOLDER]        (default out/heldout)

Reads OUT/<world>/eval_<row>_s<seed>.json, OUT/<world>/eval_sd_heuristic.json (``--build-worlds``) and the steps of
OUT/run_<row>_s<seed>/metrics.jsonl. Worlds come tuning worlds first (``tune*``), then by name.

1. One line per world and row: the seeds found, and the mean over them of the steps, DET_l, AP@1 / 2 / 3 m, TOP_ll,
   and the recall at 1 / 2 / 3 m (GT lanes matched within each / GT lanes). Below 10 % recall at a threshold, the
   11-point AP there is its first point alone (the best precision / 11, at most 0.091): it says whether the
   top-scored lanes are right, not how many lanes a model finds; the recall does.
2. Where the defaults rows ``sd``, ``sat``, ``both`` were run: one line per world, then the means of the tuning worlds
   (``tune*``, where choices are made) and of the test worlds (``test*``): the SD heuristic and each modality's
   DET_l / TOP_ll (AP@1 m), and whether the paper's order SD + satellite > satellite only > SD only > heuristic holds
   on each metric.

``--defaults-suffix _mix4``: table 2 for the rows ``sd_mix4``, ``sat_mix4``, ``both_mix4`` instead (the defaults trained
on other data, e.g. the mixture of the tuning worlds of ``experiments.mix_worlds``). ``--defaults-rows sat=ROW``:
table 2 with row ROW for that modality (a change that leaves the other modalities as they were).

``--real FOLDER``: one line per evaluation in a folder of experiments/eval_real_sample.sh (runs scored on every frame
of the real sample).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

HEURISTIC = "sd_heuristic"
DEFAULTS = ("sd", "sat", "both")  # the shipped recipe per modality, rows without overrides
LABEL = {HEURISTIC: "SD heuristic", "sd": "SD only", "sat": "satellite only", "both": "SD + satellite"}
EVAL_FILE = re.compile(r"eval_(?P<row>.+)_s(?P<seed>\d+)\.json")
THRESHOLDS_M = ("1.0", "2.0", "3.0")


def last_step(run: Path) -> int | None:
    """The last step a run logged (metrics.jsonl), None without one."""
    metrics = run / "metrics.jsonl"
    if not metrics.is_file():
        return None
    steps = [json.loads(line).get("step") for line in metrics.read_text().splitlines() if line.strip()]
    return max((s for s in steps if s is not None), default=None)


def eval_line(path: Path) -> str:
    """One evaluation's figures on one line."""
    d = json.loads(path.read_text())
    aps = "/".join(f"{d['DET_l_per_threshold'][t]:.3f}" for t in THRESHOLDS_M)
    return (
        f"DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  (AP@1/2/3 m {aps}, recall@1 m {recall_at(d, '1.0'):.3f}, "
        f"{d['n_frames']} frames)"
    )


def recall_at(d: dict, threshold: str) -> float:
    """GT lanes matched within ``threshold`` metres ("1.0", "2.0", "3.0") / GT lanes (NaN without the counts)."""
    tp = d.get("tp_per_threshold", {}).get(threshold)
    return tp / d["n_gt"] if tp is not None and d.get("n_gt") else float("nan")


def world_scores(out: Path, world: Path) -> dict[str, dict]:
    """row → the mean over its seeds of DET_l, TOP_ll, AP@1/2/3 m and steps, with the seed and frame counts."""
    runs: dict[str, list[tuple[dict, int | None]]] = {}
    heuristic = world / f"eval_{HEURISTIC}.json"
    if heuristic.is_file():
        runs[HEURISTIC] = [(json.loads(heuristic.read_text()), None)]
    for path in sorted(world.glob("eval_*_s*.json")):
        m = EVAL_FILE.fullmatch(path.name)
        if m:
            steps = last_step(out / f"run_{m['row']}_s{m['seed']}")
            runs.setdefault(m["row"], []).append((json.loads(path.read_text()), steps))
    return {row: mean_scores(found) for row, found in runs.items()}


def mean_scores(found: list[tuple[dict, int | None]]) -> dict:
    evals = [d for d, _ in found]
    steps = [s for _, s in found if s is not None]
    mean = {k: sum(d[k] for d in evals) / len(evals) for k in ("DET_l", "TOP_ll")}
    mean.update({t: sum(d["DET_l_per_threshold"][t] for d in evals) / len(evals) for t in THRESHOLDS_M})
    mean.update({f"recall_{t}": sum(recall_at(d, t) for d in evals) / len(evals) for t in THRESHOLDS_M})
    mean.update(seeds=len(evals), frames=evals[0]["n_frames"], steps=sum(steps) / len(steps) if steps else None)
    return mean


def rows_table(scores: dict[str, dict[str, dict]]) -> list[str]:
    head = "| world | row | seeds | steps | DET_l | AP@1 / 2 / 3 m | TOP_ll | recall@1 / 2 / 3 m | val frames |"
    lines = [head, "| --- " * 9 + "|"]
    for world, rows in scores.items():
        for row, s in sorted(rows.items(), key=lambda kv: (kv[0] != HEURISTIC, kv[0])):
            name, seeds = (LABEL[row], "—") if row == HEURISTIC else (row, s["seeds"])
            steps = "—" if s["steps"] is None else f"{s['steps']:,.0f}"
            aps = " / ".join(f"{s[t]:.3f}" for t in THRESHOLDS_M)
            recalls = " / ".join(f"{s[f'recall_{t}']:.3f}" for t in THRESHOLDS_M)
            scored = f"{s['DET_l']:.4f} | {aps} | {s['TOP_ll']:.4f} | {recalls}"
            lines.append(f"| {world} | {name} | {seeds} | {steps} | {scored} | {s['frames']} |")
    return lines


def order(row: dict, metric: str) -> str:
    """Whether SD + satellite > satellite only > SD only > heuristic holds on ``metric`` ("—" with one missing)."""
    models = ("both", "sat", "sd", HEURISTIC)
    if not all(m in row for m in models):
        return "—"
    v = [row[m][metric] for m in models]
    return "yes" if all(a > b for a, b in zip(v, v[1:])) else "no"


def defaults_cell(row: dict, model: str) -> str:
    """DET_l / TOP_ll, and AP@1 m for a learned model."""
    if model not in row:
        return "—"
    s = row[model]
    return f"{s['DET_l']:.4f} / {s['TOP_ll']:.4f}" + ("" if model == HEURISTIC else f" ({s['1.0']:.3f})")


def defaults_line(name: str, row: dict) -> str:
    cells = " | ".join(defaults_cell(row, m) for m in (HEURISTIC, *DEFAULTS))
    frames = next((r["frames"] for r in row.values()), 0)
    seeds = max((r["seeds"] for m, r in row.items() if m != HEURISTIC), default=0)
    return f"| {name} | {frames} | {seeds} | {cells} | {order(row, 'DET_l')} | {order(row, 'TOP_ll')} |"


def defaults_table(scores: dict[str, dict[str, dict]]) -> list[str]:
    head = " | ".join(LABEL[m] for m in (HEURISTIC, *DEFAULTS))
    lines = [f"| world | val frames | seeds | {head} | DET_l order | TOP_ll order |", "| --- " * 9 + "|"]
    models = (HEURISTIC, *DEFAULTS)
    scores = {world: {m: rows[m] for m in models if m in rows} for world, rows in scores.items()}
    lines += [defaults_line(world, rows) for world, rows in scores.items()]
    for prefix, kind in (("tune", "tuning"), ("test", "test")):  # the means choices are made on, then the check
        group = [rows for world, rows in scores.items() if world.startswith(prefix)]
        if len(group) < 2:
            continue
        mean = {}
        for m in models:
            found = [rows[m] for rows in group if m in rows]
            if len(found) == len(group):
                mean[m] = {k: sum(r[k] for r in found) / len(found) for k in ("DET_l", "TOP_ll", "1.0")}
                mean[m].update(seeds=min(r["seeds"] for r in found), frames=sum(r["frames"] for r in found))
        lines.append(defaults_line(f"mean of {len(group)} {kind} worlds", mean))
    return lines


def defaults_rows(rows: dict[str, dict], suffix: str = "", named: dict[str, str] | None = None) -> dict[str, dict]:
    """The heuristic and the rows sd<suffix>, sat<suffix>, both<suffix> of one world, named sd, sat, both, or for a
    modality in ``named`` the row it names (a row missing stays missing: table 2 prints "—", never another row in
    its place)."""
    source = {m: (named or {}).get(m, m + suffix) for m in DEFAULTS}
    picked = {m: rows[source[m]] for m in DEFAULTS if source[m] in rows}
    return {**({HEURISTIC: rows[HEURISTIC]} if HEURISTIC in rows else {}), **picked}


def real_table(folder: Path) -> list[str]:
    lines = ["| real sample | DET_l | AP@1 / 2 / 3 m | TOP_ll | frames |", "| --- " * 5 + "|"]
    for path in sorted(folder.glob("eval_*.json")):
        d = json.loads(path.read_text())
        aps = " / ".join(f"{d['DET_l_per_threshold'][t]:.3f}" for t in THRESHOLDS_M)
        lines.append(
            f"| {path.stem.removeprefix('eval_')} | {d['DET_l']:.4f} | {aps} | {d['TOP_ll']:.4f} | {d['n_frames']} |"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m experiments.table", description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=Path("out/heldout"))
    ap.add_argument("--real", type=Path, help="a folder of experiments/eval_real_sample.sh")
    ap.add_argument("--defaults-suffix", default="", help="table 2 for rows sd<SUFFIX>, sat<SUFFIX>, both<SUFFIX>")
    ap.add_argument(
        "--defaults-rows",
        nargs="+",
        default=[],
        metavar="MODALITY=ROW",
        help="table 2 with these rows for these modalities (sat=sat_fast_targets)",
    )
    args = ap.parse_args(argv)
    named = dict(pair.split("=", 1) for pair in args.defaults_rows if "=" in pair)
    if len(named) < len(args.defaults_rows) or set(named) - set(DEFAULTS):
        ap.error(f"--defaults-rows takes MODALITY=ROW pairs, MODALITY one of {', '.join(DEFAULTS)}")
    worlds = sorted((p.parent for p in args.out.glob("*/gt_val.json")), key=lambda p: (p.name[:4] != "tune", p.name))
    scores = {w.name: world_scores(args.out, w) for w in worlds}
    print("\n".join(rows_table(scores)))
    defaults = {w: defaults_rows(rows, args.defaults_suffix, named) for w, rows in scores.items()}
    if any(m in rows for rows in defaults.values() for m in DEFAULTS):
        print("\n" + "\n".join(defaults_table(defaults)))
    if args.real:
        print("\n" + "\n".join(real_table(args.real)))


if __name__ == "__main__":
    main()
