"""Shared command-line plumbing: one-line errors, JSON output."""

from __future__ import annotations

import json
import sys
from typing import Any

import typer

STATE = {"debug": False}


def fail(message: str, code: int = 2) -> None:
    """Print one line naming the problem and exit."""
    typer.echo(f"error: {message}".replace("\n", " "), err=True)
    raise typer.Exit(code)


def emit_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, separators=(",", ":")) + "\n")
    sys.stdout.flush()
