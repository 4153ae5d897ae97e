"""A Ctrl-C whose ``KeyboardInterrupt`` Python dropped (it landed inside a finaliser) still stops the next commit:
the tasks left, the predictions file, the training step; and one that lands the instant a temporary file was
created, before its writer's cleanup is in place, leaves no temporary once ``smart`` has handled it."""

from __future__ import annotations

import json
import os
import signal

import pytest

from smartdata import ctrl_c_latch
from smartdata.dataset import executors
from smartdata.json_map_writer import JsonMapWriter


class _SwallowsCtrlC:
    """An object whose finaliser is running when SIGINT lands: Python reports "Exception ignored" and goes on."""

    def __del__(self) -> None:
        signal.raise_signal(signal.SIGINT)


@pytest.fixture
def latch():
    old = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    ctrl_c_latch.install()
    yield
    ctrl_c_latch.install()  # forgets the signal
    signal.signal(signal.SIGINT, old)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_python_drops_a_ctrl_c_that_lands_in_a_finaliser_and_the_latch_keeps_it(latch):
    _SwallowsCtrlC()  # no reference kept: the finaliser runs here, and its KeyboardInterrupt goes nowhere
    assert ctrl_c_latch.received()
    with pytest.raises(KeyboardInterrupt):
        ctrl_c_latch.raise_if_received()


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_dropped_ctrl_c_stops_the_build_tasks_left(latch, monkeypatch):
    ran: list[int] = []

    def run_task(spec: int) -> dict:
        ran.append(spec)
        if spec == 1:
            _SwallowsCtrlC()
        return {"task": spec}

    monkeypatch.setattr(executors, "run_task", run_task)
    done: list[dict] = []
    with pytest.raises(KeyboardInterrupt):
        executors.run_local([0, 1, 2, 3], 1, done.append)  # type: ignore[list-item]
    assert ran == [0, 1] and len(done) == 2


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_dropped_ctrl_c_keeps_a_streamed_file_from_replacing_its_target(latch, tmp_path):
    target = tmp_path / "predictions.json"
    target.write_text("earlier\n")
    with pytest.raises(KeyboardInterrupt):
        with JsonMapWriter(target) as w:
            w.write("a", {"x": 1})
            _SwallowsCtrlC()
    assert target.read_text() == "earlier\n" and sorted(p.name for p in tmp_path.iterdir()) == ["predictions.json"]


def test_a_ctrl_c_in_the_instant_after_a_temporary_is_created_leaves_nothing_after_cleanup(tmp_path, monkeypatch):
    """The test of ``smart predict`` freezes the child the moment its temporary appears: a Ctrl-C there lands before
    the writer's own cleanup is in place. ``remove_own_temps`` (run by ``smart`` on an interrupt) removes it, and
    leaves alone what was renamed into place and other processes' temporaries."""
    from smartdata import atomic

    done = tmp_path / "done.json"
    atomic.atomic_write_json(done, {"a": 1})
    other = tmp_path / ".tmp-x.json.otherhost.1.abcd"
    other.write_text("another process's")
    real_open = os.open

    def open_then_ctrl_c(path, flags, mode=0o777):
        fd = real_open(path, flags, mode)
        os.close(fd)
        raise KeyboardInterrupt  # the signal handled right after the file came to exist

    monkeypatch.setattr(atomic.os, "open", open_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        JsonMapWriter(tmp_path / "predictions.json")
    monkeypatch.setattr(atomic.os, "open", real_open)
    left = [p.name for p in tmp_path.glob(".tmp-predictions.json.*")]
    assert len(left) == 1  # what a Ctrl-C in that instant used to leave behind
    assert atomic.remove_own_temps() == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([done.name, other.name])
    assert json.loads(done.read_text()) == {"a": 1}
