"""Discrete Fréchet distance (Eiter & Mannila) for many curve pairs at once.

For a = (a_1 … a_n), b = (b_1 … b_m) and d(i, j) = ‖a_i − b_j‖₂ (double precision):

    C(1,1) = d(1,1);  C(i,1) = max(C(i−1,1), d(i,1));  C(1,j) = max(C(1,j−1), d(1,j))
    C(i,j) = max(min(C(i−1,j), C(i,j−1), C(i−1,j−1)), d(i,j));   F(a, b) = C(n, m).

Pairs of equal shapes are processed together: the recurrence runs over the n·m cells, each step a
vector operation over the batch ``[B]``. Memory stays bounded by ``chunk_pairs``.
"""

from __future__ import annotations

import numpy as np


def frechet_batch(a: np.ndarray, b: np.ndarray, chunk_pairs: int = 4096) -> np.ndarray:
    """F for ``a`` ``[B, n, 3]`` and ``b`` ``[B, m, 3]`` → ``[B]`` float64."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    out = np.empty(len(a), dtype=np.float64)
    for s in range(0, len(a), chunk_pairs):
        out[s : s + chunk_pairs] = _frechet_chunk(a[s : s + chunk_pairs], b[s : s + chunk_pairs])
    return out


def _frechet_chunk(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The recurrence with the batch as the last, contiguous axis (``[n, m, B]``), in preallocated buffers small
    enough for the cache: every step reads and writes whole cache lines (``[B, n, m]`` made it a strided gather)."""
    n, m = a.shape[1], b.shape[1]
    at = np.ascontiguousarray(a.transpose(1, 2, 0))  # [n, 3, B]
    bt = np.ascontiguousarray(b.transpose(1, 2, 0))  # [m, 3, B]
    d = np.square(at[:, None, 0] - bt[None, :, 0])  # [n, m, B]; squares summed in x, y, z order, as d(i, j) reads
    d += np.square(at[:, None, 1] - bt[None, :, 1])
    d += np.square(at[:, None, 2] - bt[None, :, 2])
    np.sqrt(d, out=d)
    prev = np.maximum.accumulate(d[0], axis=0)  # row 0: C(1, j), [m, B]
    row = np.empty_like(prev)
    best = np.empty_like(prev[0])
    for i in range(1, n):
        np.maximum(prev[0], d[i, 0], out=row[0])
        for j in range(1, m):
            np.minimum(prev[j], row[j - 1], out=best)
            np.minimum(best, prev[j - 1], out=best)
            np.maximum(best, d[i, j], out=row[j])
        prev, row = row, prev
    return prev[m - 1].copy()


def frechet_pair(a: np.ndarray, b: np.ndarray) -> float:
    """Reference implementation for one pair (plain Python loops), used in tests and the benchmark baseline."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n, m = len(a), len(b)
    c = np.full((n, m), -1.0)
    for i in range(n):
        for j in range(m):
            dx, dy, dz = a[i] - b[j]
            dij = float(np.sqrt(dx * dx + dy * dy + dz * dz))
            if i == 0 and j == 0:
                c[i, j] = dij
            elif i == 0:
                c[i, j] = max(c[0, j - 1], dij)
            elif j == 0:
                c[i, j] = max(c[i - 1, 0], dij)
            else:
                c[i, j] = max(min(c[i - 1, j], c[i, j - 1], c[i - 1, j - 1]), dij)
    return float(c[n - 1, m - 1])
