"""JSON-shaped nested lists → NumPy arrays, fast: one ``np.fromiter`` over a flattened iterator per frame.

``np.asarray`` on nested lists first walks them to discover the shape; here the shape is checked with ``len`` (C-level
``map``) and the values are read in one pass, about twice as fast. Both return None for anything irregular (ragged,
non-numeric, nested deeper), so that the caller can fall back to a per-lane path whose errors name the lane.
Python floats are doubles, so ``float64 → float32`` gives the same float32 values as ``np.asarray(x, float32)``.
"""

from __future__ import annotations

from itertools import chain

import numpy as np

_flat = chain.from_iterable


def stack_lanes(lanes: list) -> np.ndarray | None:
    """``[N][P][3]`` numbers → ``[N, P, 3]`` float32, or None when the lanes are not all ``[P, 3]``."""
    if not lanes or not isinstance(lanes[0], (list, tuple)):
        return None
    p = len(lanes[0])
    if any(len(lane) != p for lane in lanes) or not all(isinstance(lane, (list, tuple)) for lane in lanes):
        return None
    points = list(_flat(lanes))
    if not all(isinstance(pt, (list, tuple)) for pt in points) or any(n != 3 for n in map(len, points)):
        return None
    try:
        values = np.fromiter(_flat(points), dtype=np.float64, count=len(points) * 3)
    except (TypeError, ValueError):
        return None
    return values.astype(np.float32).reshape(len(lanes), p, 3)


def square_matrix(rows: object, n: int) -> np.ndarray | None:
    """``[n][n]`` numbers → ``[n, n]`` float64, or None when ``rows`` is not a list of n lists of n numbers."""
    if not isinstance(rows, list) or len(rows) != n or not all(isinstance(r, list) for r in rows):
        return None
    if any(len(r) != n for r in rows):
        return None
    try:
        return np.fromiter(_flat(rows), dtype=np.float64, count=n * n).reshape(n, n)
    except (TypeError, ValueError):
        return None
