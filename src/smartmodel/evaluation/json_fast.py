"""The fast path for JSON lane sets: simdjson straight into the evaluator's arrays, no Python float per number.

``lane_sets_from_json_file(path, is_gt)`` reads the layouts that ``mapping`` reads (our JSON form, optionally inside
``{"results": …}`` and ``{"predictions": …}`` / ``{"annotation": …}``). msgspec splits the file (memory-mapped,
not copied: our writers replace a file by renaming, never truncate it in place) into one raw JSON value per frame;
each frame is parsed by one reused pysimdjson parser, whose lazy proxies give each lane's points and the frame's
``topology_lclc`` as flat double buffers (``Array.as_buffer``), then float32 as in ``json_arrays`` (double →
float32, as the general path does: the arrays are bit-identical). Per frame, not the whole document: pysimdjson
finds a key of an object by scanning it, so a whole-document parse costs O(frames²) lookups (33 s for 40,000
frames), and its memory grows with the file (simdjson stops at 4 GB).

It returns None for anything it cannot prove regular, and ``io`` then reads the same file on the general path
(msgspec + ``mapping``), whose errors name the file, the frame and the lane. None, never an error of its own: for
bytes that are not JSON, NaN tokens, integers beyond 64 bits, a duplicated key inside a frame (simdjson would take
the first value, ``dict`` the last; a repeated frame key changes the count below), bare point lists as lanes, a
non-numeric value, a topology row of the wrong length, arrays where a number belongs, or any frame that
``LaneSet.from_arrays`` rejects.

Why the result is what the general path gives. ``as_buffer`` flattens nested arrays and checks only that every
leaf is a number, so the reader checks the shape itself: each point is an array of length 3 (``len``), each
topology row one of length N. Nesting deeper (``[[1], 2, 3]``) would still pass those checks, so it also counts the
arrays it has seen (plus those inside the other values it walks) and compares that with the number of ``[`` bytes
in the file, which is at least the number of arrays in it: equal only when no other array exists anywhere and no
string holds a ``[`` (then it falls back: slower, still right).
"""

from __future__ import annotations

import mmap
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from ..errors import EvaluationInputError
from .frame_data import LaneSet
from .mapping import META_FIELDS, TOPOLOGY_MISSING

try:
    import simdjson
except ImportError:  # an accelerator only: without it every file takes the general path
    simdjson = None  # type: ignore[assignment]  # None: the accelerator is missing

# simdjson's lazy proxies come in as Any: the reader checks their types itself (type(x) is Array, …). Two places
# where pysimdjson's stub is narrower than the code are marked: len() of an array's items (a number raises the
# TypeError that means "fall back") and Array.as_buffer (an ArrayBuffer with .size; the stub says bytes)
Buffer = bytes | mmap.mmap

__all__ = ["lane_sets_from_json", "lane_sets_from_json_file", "open_bracket_count"]

_FRAME_KEYS = ("lane_centerline", "topology_lclc", *META_FIELDS)
_NUMBER = (float, int)  # not bool (True is an int): the general path reads it as 1.0, here it falls back
_CHUNK = 1 << 20
_RAW_VALUES = dict[str, msgspec.Raw]


class _NotRegular(Exception):
    """Raised inside the reader when the fast path does not apply; never leaves this module."""


def open_bracket_count(data: Buffer) -> int:
    """The number of ``[`` bytes in ``data`` (in 1 MiB slices: a temporary of the file's size would cost more)."""
    view = np.frombuffer(data, dtype=np.uint8)
    return sum(int(np.count_nonzero(view[i : i + _CHUNK] == 0x5B)) for i in range(0, len(view), _CHUNK))


def lane_sets_from_json_file(path: str | Path, is_gt: bool) -> dict[str, LaneSet] | None:
    """``lane_sets_from_json`` on the file, memory-mapped; None also when it cannot be mapped (empty, unreadable)."""
    if simdjson is None:
        return None
    try:
        with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return lane_sets_from_json(data, is_gt)
    except (OSError, ValueError):  # the general path reads the file again and says what is wrong with it
        return None


def lane_sets_from_json(data: Buffer, is_gt: bool) -> dict[str, LaneSet] | None:
    """``{frame_key: LaneSet}`` from the bytes of a JSON lane-set file (any buffer), or None: read it the general
    way."""
    if simdjson is None:
        return None
    reader = _Reader(is_gt)
    try:
        out = reader.read(data)
    except (_NotRegular, EvaluationInputError, ValueError, TypeError, KeyError, IndexError, RuntimeError):
        return None  # ValueError: not JSON, NaN tokens (msgspec's errors too); RuntimeError: a 65-bit integer
    return out if open_bracket_count(data) == reader.arrays else None


class _Reader:
    def __init__(self, is_gt: bool) -> None:
        self.is_gt = is_gt
        self.arrays = 0  # arrays seen (each checked to be one), to compare with the "[" bytes

    def read(self, data: Buffer) -> dict[str, LaneSet]:
        frames = msgspec.json.decode(data, type=_RAW_VALUES)  # a dict, as the general path's: the last of a key
        if "results" in frames:  # the official submission's wrapper (not an object: the general path says so)
            for key, raw in frames.items():
                if key != "results":
                    self.arrays += _arrays_in(msgspec.json.decode(raw))
            frames = msgspec.json.decode(frames["results"], type=_RAW_VALUES)
        parser = simdjson.Parser()
        out = {}
        for key, raw in frames.items():
            out[key] = self._frame(key, parser.parse(raw))  # no proxy outlives its frame: the parser is reused
        return out

    def _keys(self, obj: Any) -> list[str]:
        """The keys of a JSON object, each once (a duplicated key: the general path's ``dict`` keeps the last)."""
        if type(obj) is not simdjson.Object:
            raise _NotRegular
        keys = list(obj)
        if len(set(keys)) != len(keys):
            raise _NotRegular
        return keys

    def _walk_others(self, obj: Any, keys: list[str], known: tuple[str, ...]) -> None:
        """Count the arrays inside the values of ``obj`` that the reader does not use."""
        for key in keys:
            if key not in known:
                self.arrays += _arrays_in(_python(obj[key]))

    def _frame(self, key: str, frame: Any) -> LaneSet:
        keys = self._keys(frame)
        for wrapper in ("predictions", "annotation"):  # the official submission / ground-truth pickles' nesting
            if wrapper in keys:
                self._walk_others(frame, keys, (wrapper,))
                frame = frame[wrapper]
                keys = self._keys(frame)
        if "lane_centerline" not in keys:
            raise _NotRegular
        self._walk_others(frame, keys, _FRAME_KEYS)
        meta = {}
        for m in META_FIELDS:
            if m in keys:
                meta[m] = _python(frame[m])
                self.arrays += _arrays_in(meta[m])
        points, confidence = self._lanes(frame["lane_centerline"])
        n = len(points)
        topology = None
        if "topology_lclc" in keys:
            topology = self._topology(frame["topology_lclc"], n)
        elif n > 1:
            meta[TOPOLOGY_MISSING] = True  # scored as "no links"; `smart eval` warns (or fails with --strict)
        return LaneSet.from_arrays(key, points, topology, confidence, meta)

    def _lanes(self, lanes: Any) -> tuple[np.ndarray | list[np.ndarray], np.ndarray | None]:
        """``(points, confidence)``: ``[N, P, 3]`` float32 (a list of ``[P_i, 3]`` when ragged), ``[N]`` or None."""
        if type(lanes) is not simdjson.Array:
            raise _NotRegular
        self.arrays += 1
        buffers, confidences, counts = [], [], set()
        layout = None
        for lane in lanes:
            if type(lane) is not simdjson.Object:
                raise _NotRegular  # a bare point list: the general path
            keys = tuple(lane)
            if keys != layout:  # checked once per run of lanes with the same keys
                if len(set(keys)) != len(keys) or "points" not in keys:
                    raise _NotRegular
                if not self.is_gt and "confidence" not in keys:
                    raise _NotRegular
                layout = keys
            pts = lane["points"]
            if type(pts) is not simdjson.Array:
                raise _NotRegular
            n_points = len(pts)
            # a number here raises TypeError (the fallback); an empty lane is not {3} either
            if set(map(len, pts)) != {3}:  # type: ignore[arg-type]
                raise _NotRegular
            buffer = pts.as_buffer(of_type="d")  # TypeError for a leaf that is not a number, or an object
            if buffer.size != 24 * n_points:  # type: ignore[attr-defined]  # an ArrayBuffer, not bytes
                raise _NotRegular
            self.arrays += 1 + n_points
            buffers.append(buffer)
            counts.add(n_points)
            if not self.is_gt:
                c = lane["confidence"]
                if type(c) not in _NUMBER:
                    raise _NotRegular
                confidences.append(c)
        n = len(buffers)
        confidence = None if self.is_gt else np.fromiter(confidences, dtype=np.float64, count=n)
        if n == 0:
            return np.zeros((0, 11, 3), np.float32), confidence
        if len(counts) == 1:  # the usual case: one array for the frame
            flat = np.frombuffer(b"".join(buffers), dtype=np.float64)
            return flat.astype(np.float32).reshape(n, counts.pop(), 3), confidence
        return [np.frombuffer(b, dtype=np.float64).astype(np.float32).reshape(-1, 3) for b in buffers], confidence

    def _topology(self, rows: Any, n: int) -> np.ndarray | None:
        if rows is None:
            return None
        if type(rows) is not simdjson.Array:
            raise _NotRegular
        self.arrays += 1
        if len(rows) == 0:
            return None  # as the general path: no edges
        if len(rows) != n or set(map(len, rows)) != {n}:  # type: ignore[arg-type]  # a number raises TypeError
            raise _NotRegular
        buffer = rows.as_buffer(of_type="d")
        if buffer.size != 8 * n * n:  # type: ignore[attr-defined]  # an ArrayBuffer, not bytes
            raise _NotRegular
        self.arrays += n
        return np.frombuffer(buffer, dtype=np.float64).reshape(n, n)


def _python(value: Any) -> Any:
    """A proxy as the plain value msgspec would have decoded (lists and dicts); scalars as they are."""
    if type(value) is simdjson.Array:
        return value.as_list()
    if type(value) is simdjson.Object:
        return value.as_dict()
    return value


def _arrays_in(value: object) -> int:
    if isinstance(value, list):
        return 1 + sum(_arrays_in(v) for v in value)
    if isinstance(value, dict):
        return sum(_arrays_in(v) for v in value.values())
    return 0
