"""Greedy matching by confidence, per frame and threshold (OpenLane-V2 v2.1).

Each prediction p gets its nearest GT lane j*(p) = argmin_i D(g_i, p) (lowest index on ties) at distance
d*(p). Visiting predictions by decreasing confidence (stable), p is a true positive iff d*(p) < τ and
j*(p) was not taken by an earlier prediction; there is no fallback to the second-nearest lane.
Equivalently: p is a TP iff d*(p) < τ and p is the first, in confidence order, of the predictions with
d* < τ that share its j*. Returns, for each prediction in list order, the matched GT index or −1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def match_frame(dist: np.ndarray, confidence: np.ndarray, threshold_m: float) -> np.ndarray:
    """``dist`` ``[N, M]`` relaxed distances, ``confidence`` ``[M]`` → ``[M]`` int (GT index or −1)."""
    return match_thresholds(dist, confidence, (threshold_m,))[0]


def match_thresholds(dist: np.ndarray, confidence: np.ndarray, thresholds_m: Sequence[float]) -> list[np.ndarray]:
    """``match_frame`` for several thresholds: the nearest GT lanes and the confidence order are found once."""
    n, m = dist.shape
    if n == 0 or m == 0:
        return [np.full(m, -1, dtype=np.int64) for _ in thresholds_m]
    nearest = np.argmin(dist, axis=0)  # first index on ties
    d_star = dist[nearest, np.arange(m)]
    order = np.argsort(-confidence, kind="stable")
    d_ordered = d_star[order]
    out = []
    for tau in thresholds_m:
        matched = np.full(m, -1, dtype=np.int64)
        candidates = order[d_ordered < tau]
        if len(candidates):
            _, first = np.unique(nearest[candidates], return_index=True)
            winners = candidates[first]
            matched[winners] = nearest[winners]
        out.append(matched)
    return out
