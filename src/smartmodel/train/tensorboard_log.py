"""``RUN/tb/``: the run's training records, validation scores and learning rate as TensorBoard scalars
(``torch.utils.tensorboard``), written by rank 0 beside ``metrics.jsonl``, which stays the record of the run.

A record ``{"step": k, "loss": …, "lr": …, "val": {"DET_l": …}}`` becomes the scalars ``train/loss``, ``train/lr``
and ``val/DET_l`` at step k; nested dicts (``val/DET_l_per_threshold/1.0``) and non-numbers are flattened or
skipped. ``tensorboard --logdir RUN/tb`` shows them.
"""

from __future__ import annotations

from pathlib import Path

TB_DIR = "tb"


class TensorBoardLog:
    def __init__(self, run_dir: Path, enabled: bool) -> None:
        self._writer = None
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(log_dir=str(Path(run_dir) / TB_DIR))

    def write(self, rec: dict) -> None:
        if self._writer is None or "step" not in rec:
            return
        step = int(rec["step"])
        for tag, value in scalars(rec):
            self._writer.add_scalar(tag, value, step)
        self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()


def scalars(rec: dict, prefix: str = "") -> list[tuple[str, float]]:
    """``(tag, value)`` for every number of a metrics record: training keys under ``train/``, ``val`` under ``val/``."""
    out = []
    for key, value in rec.items():
        if key == "step":
            continue
        tag = f"{prefix}{key}" if prefix else ("val" if key == "val" else f"train/{key}")
        if isinstance(value, dict):
            out += scalars(value, tag + "/")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append((tag, float(value)))
    return out
