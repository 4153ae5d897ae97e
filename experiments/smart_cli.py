"""Calling the ``smart`` command beside this Python (``.venv/bin/smart``): one step of an experiment, its output
into a log file, a failure as one ``StepFailed`` that names the log."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SMART = Path(sys.executable).parent / "smart"


class StepFailed(Exception):
    """A `smart` command of an experiment exited non-zero; the message names its log."""


def smart(args: list, log: Path, stdout: Path | None = None, cwd: Path | None = None, threads: int = 0) -> None:
    """``smart ARGS``, its stderr (and stdout, unless ``stdout`` names a file for it) appended to ``log``.
    ``threads`` > 0 sets OMP_NUM_THREADS (one thread per model reproduces a row however busy the machine is)."""
    if not SMART.is_file():
        raise StepFailed(f"{SMART}: not found; install the project first (make install)")
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)} if threads else None
    command = [str(SMART), *map(str, args)]
    with open(log, "a") as err:
        done = subprocess.run(command, cwd=cwd, env=env, stdout=subprocess.PIPE if stdout else err, stderr=err)
    if done.returncode:
        raise StepFailed(f"smart {args[0]} exited {done.returncode}: see {log}")
    if stdout:
        tmp = stdout.with_name(f".tmp-{stdout.name}")
        tmp.write_bytes(done.stdout)
        tmp.replace(stdout)
