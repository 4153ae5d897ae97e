"""Helpers of the fault tests (no tests here): interrupting a child in a state where it certainly still works,
killing it at chosen moments, and limits on the size of the files a process may write."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from typing import Callable

from tests.conftest import sigint_as_on_a_terminal


def start_smart(argv: list, preexec_fn=sigint_as_on_a_terminal, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "smartmodel.cli", *map(str, argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=preexec_fn,
        env=env,
    )


def wait_for(proc: subprocess.Popen, ready: Callable[[], bool], timeout_s: float = 120) -> None:
    deadline = time.time() + timeout_s
    while time.time() < deadline and proc.poll() is None and not ready():
        time.sleep(0.01)
    assert proc.poll() is None, f"the child ended (status {proc.returncode}) before the state the test waits for"
    assert ready(), "the child never reached the state the test waits for"


def interrupt_while_working(
    argv: list, ready: Callable[[], bool], still_working: Callable[[], bool], timeout_s: float = 120
) -> subprocess.CompletedProcess:
    """Run ``smart argv``; once ``ready()``, freeze the child (SIGSTOP), check on disk that it has not finished
    (``still_working()``), queue SIGINT and let it go on (SIGCONT): the interrupt lands while it works, never
    after it finished, however slow or fast the machine."""
    proc = start_smart(argv)
    try:
        wait_for(proc, ready, timeout_s)
        os.kill(proc.pid, signal.SIGSTOP)
        try:
            assert still_working(), "the child had already finished its work when it was frozen"
            proc.send_signal(signal.SIGINT)
        finally:
            os.kill(proc.pid, signal.SIGCONT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def file_size_limit(max_bytes: int):
    """``preexec_fn`` of a child whose files may not grow past ``max_bytes`` (``ulimit -f``): a write beyond gets
    EFBIG (SIGXFSZ ignored, as ``smart`` does itself)."""

    def apply() -> None:
        sigint_as_on_a_terminal()
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    return apply


@contextmanager
def files_limited_to(max_bytes: int):
    """The same limit inside this process, for one block (writers called in-process); restored afterwards."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)
