"""The end-of-build summary table and ``smart dataset info``."""

from __future__ import annotations

from collections import Counter

from rich.console import Console
from rich.table import Table

from .skip_summary import EXAMPLE_CHARS, MAX_KINDS, group_skips


def print_summary(manifest: dict, console: Console, city_counts: Counter | None = None) -> None:
    c = manifest["counts"]
    t = Table(title=f"dataset {manifest['name']} (schema v{manifest['schema_version']})")
    t.add_column("item")
    t.add_column("value", justify="right")
    t.add_row("inputs", str(c["inputs"]))
    t.add_row("inputs skipped", str(c["inputs_skipped"]))
    t.add_row("frames", str(c["frames"]))
    t.add_row("frames skipped", str(c["frames_skipped"]))
    t.add_row("shards", str(c["shards"]))
    t.add_row("size", f"{c['bytes'] / 1e6:.2f} MB")
    for city, n in sorted((city_counts or {}).items()):
        t.add_row(f"frames in {city}", str(n))
    t.add_row("imagery", ", ".join(manifest["sources"]["imagery"]["labels"]))
    t.add_row("SD source", str(manifest["sources"]["sd"]["source"]))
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
