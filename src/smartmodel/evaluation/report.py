"""A rich table of an evaluation result."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from .evaluate import EvaluationResult


def print_table(result: EvaluationResult, title: str = "OpenLane-V2 lane metrics (v2.1)") -> None:
    table = Table(title=f"{title}: {result.n_frames} frames, {result.n_gt} GT lanes, {result.n_pred} predictions")
    table.add_column("group")
    table.add_column("metric")
    for t in result.DET_l_per_threshold:
        table.add_column(f"@{t} m", justify="right")
    table.add_column("mean", justify="right")
    rows = [("all", result)] + sorted(result.by_group.items())
    for name, r in rows:
        table.add_row(name, "DET_l", *(f"{v:.4f}" for v in r.DET_l_per_threshold.values()), f"{r.DET_l:.4f}")
        table.add_row(name, "TOP_ll", *(f"{v:.4f}" for v in r.TOP_ll_per_threshold.values()), f"{r.TOP_ll:.4f}")
    console = Console()
    console.print(table)
    if result.OLS is not None:
        console.print(f"OLS = {result.OLS:.4f}")
    if result.ignored_pred_frames:
        console.print(
            f"[yellow]{result.ignored_pred_frames} prediction frame(s) not in the ground truth were ignored[/yellow]"
        )
