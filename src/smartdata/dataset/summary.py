"""The end-of-build summary table and ``smart dataset info``."""

from __future__ import annotations

from collections import Counter

from rich.console import Console
from rich.table import Table

from .skip_summary import EXAMPLE_CHARS, MAX_KINDS, group_skips


def print_summary(manifest: dict, console: Console, city_counts: Counter | None = None) -> None:
    c = manifest.get("counts", {})  # a hand-made manifest (a view over other datasets' shards) may lack some
    t = Table(title=f"dataset {manifest.get('name', '?')} (schema v{manifest.get('schema_version', '?')})")
    t.add_column("item")
    t.add_column("value", justify="right")
    for key, label in (
        ("inputs", "inputs"),
        ("inputs_skipped", "inputs skipped"),
        ("frames", "frames"),
        ("frames_skipped", "frames skipped"),
        ("shards", "shards"),
    ):
        t.add_row(label, str(c.get(key, "—")))
    t.add_row("size", f"{c['bytes'] / 1e6:.2f} MB" if "bytes" in c else "—")
    for city, n in sorted((city_counts or {}).items()):
        t.add_row(f"frames in {city}", str(n))
    sources = manifest.get("sources", {})
    t.add_row("imagery", ", ".join(sources.get("imagery", {}).get("labels", ["—"])))
    t.add_row("SD source", str(sources.get("sd", {}).get("source", "—")))
    b = manifest.get("build", {})
    if b:
        t.add_row("build", f"{b['seconds']} s, {b['frames_per_s']} frames/s, {b['workers']} workers ({b['executor']})")
    console.print(t)
    skipped = manifest.get("skipped", [])
    if skipped:
        s = Table(title=f"skipped ({len(skipped)}, by reason; every one in skipped.jsonl)")
        s.add_column("count", justify="right")
        s.add_column("reason (one example)")
        for g in group_skips(skipped)[:MAX_KINDS]:
            s.add_row(str(g.count), g.example[:EXAMPLE_CHARS])
        console.print(s)
