"""Lane ends carried onto the crop's border, a post-processing step (``[model] border_snap_m``, or
``smart predict --border-snap-m M`` on any run; no retraining).

Ground-truth lanes are clipped at the region's edge, so a lane that runs out of the crop ends exactly on it. Models
stop short: the satellite branch's lanes are traced through the centres of its dense cells (1.6 m at
``smart_small``), so their ends sit about half a cell inside (on 160 val frames of world 11, a satellite-only
model's lanes that match a border-ended GT lane within 3 m stopped 0.82 m short at the median, and all but a tenth
by more than 0.7 m), which alone costs a lane its match at the 1 m threshold of DET_l.

For each end of each lane: the ray from the lane's last segment (first segment for its start, pointing backwards)
is followed to the first border it meets; when that is at most ``reach_m`` ahead (or at most ``OVERSHOOT_M``
behind: a point just outside the region), the end is moved there, and the lane is resampled evenly by arc length,
as the evaluator's lanes are. Lanes that end away from the border, or run along it, are unchanged.
"""

from __future__ import annotations

import numpy as np

from smartdata.geometry.polyline import resample_by_arc_length
from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

OVERSHOOT_M = 0.3  # an end this far outside the region is pulled back onto the border


def _distance_to_border_m(end: np.ndarray, heading: np.ndarray, region: EgoRegion) -> np.ndarray:
    """[N] metres along the unit ``heading`` [N, 2] from ``end`` [N, 2] to the first border ahead (≥ −OVERSHOOT_M);
    inf where none lies ahead."""
    limits = np.array([[region.x_max_m, region.y_max_m], [region.x_min_m, region.y_min_m]])  # [2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (limits[:, None, :] - end[None]) / heading[None]  # [2 borders per axis, N, 2 axes]
    t = np.where(np.isfinite(t) & (t >= -OVERSHOOT_M), t, np.inf)
    return t.min(axis=(0, 2))


def snap_ends_to_border(points_m: np.ndarray, reach_m: float, region: EgoRegion = DEFAULT_REGION) -> np.ndarray:
    """``points_m`` [N, P, ≥2] lanes in ego metres → the same lanes with their ends within ``reach_m`` of the
    border (ahead of the end, along the lane) moved onto it; a new array, float32 when the input is."""
    out = np.array(points_m, copy=True)
    if reach_m <= 0 or len(out) == 0 or out.shape[1] < 2:
        return out
    changed = np.zeros(len(out), bool)
    for end, before in ((-1, -2), (0, 1)):
        tip = out[:, end, :2].astype(np.float64)
        step = tip - out[:, before, :2]
        length = np.linalg.norm(step, axis=1)
        heading = step / np.maximum(length, 1e-9)[:, None]
        t = _distance_to_border_m(tip, heading, region)
        move = (length > 1e-6) & (t <= reach_m)
        out[move, end, :2] = tip[move] + t[move, None] * heading[move]
        changed |= move
    for i in np.nonzero(changed)[0]:
        out[i] = resample_by_arc_length(out[i], out.shape[1])
    return out
