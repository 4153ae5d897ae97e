"""A dataset's registration as a table (``smart dataset register``, ``smart dataset info``) or JSON."""

from __future__ import annotations

from rich.console import Console, JustifyMethod
from rich.table import Table

from .registration_file import AreaRegistration, DatasetRegistration


def _pair(v: tuple[float, float] | None) -> str:
    return "—" if v is None else f"{v[0]:+.2f}, {v[1]:+.2f}"


def _num(v: float | None, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def registration_table(reg: DatasetRegistration, title: str = "imagery registration") -> Table:
    t = Table(title=f"{title} (split {reg.split or 'all frames'}, ≤ {reg.frames_per_area} frames per area)")
    columns: tuple[tuple[str, JustifyMethod], ...] = (
        ("city", "left"),
        ("source", "left"),
        ("offset e, n m", "right"),
        ("applied m", "right"),
        ("method", "left"),
        ("frames", "right"),
        ("sharp.", "right"),
        ("halves m", "right"),
        ("boot. m", "right"),
    )
    for name, justify in columns:
        t.add_column(name, justify=justify)
    for a in reg.areas:
        t.add_row(
            a.city,
            a.sat_source,
            _pair(a.offset_m),
            _pair(a.applied_m),
            a.method,
            str(a.n_frames),
            _num(a.peak_sharpness, ".2f"),
            _num(a.halves_m, ".2f"),
            _num(a.bootstrap_m, ".2f"),
        )
    return t


def undetermined_lines(areas: tuple[AreaRegistration, ...] | list[AreaRegistration]) -> list[str]:
    """One line per area that got no offset: which, and why (its crops are read as stored)."""
    return [
        f"{a.city} ({a.sat_source}): no offset, crops are read as stored: {a.note}" for a in areas if a.offset_m is None
    ]


def print_registration(reg: DatasetRegistration, console: Console, title: str = "imagery registration") -> None:
    console.print(registration_table(reg, title))
    for line in undetermined_lines(reg.areas):
        console.print(line, highlight=False, soft_wrap=True, markup=False)
