"""Vehicle trajectories that follow the lane graph at realistic speeds, with some still periods.

A path is a random walk along lane successors; the speed profile cruises at 6–14 m/s and, in some
scenarios, brakes at 2.5 m/s² to a stop, waits 2–4 s and accelerates at 2 m/s². Sampled at 10 Hz.
"""

from __future__ import annotations

import numpy as np

from ..av2.hd_map import HDMap
from ..geometry.polyline import cumulative_length_m, interpolate_at_fractions

STEPS = 110
DT_S = 0.1


def random_path(hd_map: HDMap, rng: np.random.Generator, start: int, min_length_m: float) -> np.ndarray:
    pts = [hd_map.lane_segments[start].centerline()[:, :2]]
    seg = hd_map.lane_segments[start]
    total = float(cumulative_length_m(pts[0])[-1])
    while total < min_length_m and seg.successors:
        seg = hd_map.lane_segments[int(rng.choice(seg.successors))]
        c = seg.centerline()[:, :2]
        pts.append(c[1:] if np.linalg.norm(c[0] - pts[-1][-1]) < 1e-6 else c)
        total += float(cumulative_length_m(c)[-1])
    return np.concatenate(pts)


def speed_profile(rng: np.random.Generator, stop: bool) -> np.ndarray:
    """Speeds [110] in m/s: cruise, or cruise → brake → wait → accelerate back to cruise."""
    v_cruise = float(rng.uniform(6.0, 14.0))
    t_brake, wait = int(rng.integers(10, 50)), int(rng.integers(20, 40))
    phase, cur, waited, out = "cruise", v_cruise, 0, []
    for k in range(STEPS):
        if stop and phase == "cruise" and k >= t_brake:
            phase = "brake"
        if phase == "brake":
            cur = max(0.0, cur - 2.5 * DT_S)
            phase = "wait" if cur == 0.0 else phase
        elif phase == "wait":
            waited += 1
            phase = "go" if waited >= wait else phase
        elif phase == "go":
            cur = min(v_cruise, cur + 2.0 * DT_S)
        out.append(cur)
    return np.array(out)


def trajectory(
    hd_map: HDMap, rng: np.random.Generator, start: int, stop: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions [110, 2], headings [110], velocities [110, 2]) in the city frame."""
    v = speed_profile(rng, stop)
    s = np.concatenate([[0.0], np.cumsum(v[:-1] * DT_S)])
    path = random_path(hd_map, rng, start, float(s[-1]) + 10.0)
    total = float(cumulative_length_m(path)[-1])
    s = np.minimum(s, total - 0.01)
    pos = interpolate_at_fractions(path, s / total)
    ahead = interpolate_at_fractions(path, np.minimum(s + 0.5, total) / total)
    behind = interpolate_at_fractions(path, np.maximum(s - 0.5, 0) / total)
    d = ahead - behind
    heading = np.arctan2(d[:, 1], d[:, 0])
    vel = np.stack([np.cos(heading), np.sin(heading)], axis=1) * v[:, None]
    return pos, heading, vel
