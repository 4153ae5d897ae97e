"""Options shared by the model commands (device, precision, data-loader workers)."""

from __future__ import annotations

import typer

DEVICE = typer.Option(None, "--device", help="auto (CUDA when present), cpu, cuda or cuda:N.")
PRECISION = typer.Option(None, "--precision", help="fp32 (default), bf16 or fp16 (autocast; fp16 adds a GradScaler).")
WORKERS = typer.Option(None, "--workers", min=0, help="Data-loader worker processes (default: from the cores).")
