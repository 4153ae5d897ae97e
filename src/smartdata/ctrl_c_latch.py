"""A Ctrl-C that is never lost: once SIGINT arrived, no later commit point lets the run finish as if it had not.

Python turns SIGINT into ``KeyboardInterrupt`` at whatever line the main thread runs when the signal lands. If that
line is inside a finaliser (``__del__``, a weakref callback run by the garbage collector) or inside C code that
clears every Python error it meets, the exception is dropped ("Exception ignored in …", or nothing at all) and the
run carries on: a build interrupted by the user writes its manifest and exits 0.

``install()`` (called by ``smart``'s entry point) replaces Python's handler with one that remembers the signal
before it raises. The commit points — between build tasks, before a dataset's manifest, before a streamed
predictions file replaces its target, between training steps — call ``raise_if_received()``, which raises
``KeyboardInterrupt`` again if a signal arrived whose exception never reached the command. Library callers that
never ``install()`` see no change.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

_received = threading.Event()


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.set()
    raise KeyboardInterrupt


def install() -> None:
    """Take over SIGINT from Python's default handler; a SIGINT that is ignored (a job started with ``&`` by a
    non-interactive shell) or handled by someone else is left as it is. A signal remembered from an earlier
    command of this process is forgotten."""
    _received.clear()
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) in (
        signal.default_int_handler,
        _handler,
    ):
        signal.signal(signal.SIGINT, _handler)


def received() -> bool:
    return _received.is_set()


def raise_if_received() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT arrived since ``install()``; a commit point calls this first."""
    if _received.is_set():
        raise KeyboardInterrupt
