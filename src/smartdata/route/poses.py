"""Ego poses every ``spacing_m`` metres along a route, in its local frame (``local_frame``) and in WGS84.

Pose k sits at arc length s_k = k · spacing (k = 0 … ⌊L / spacing⌋) on the route polyline. Its heading is the
direction of the chord from s − h to s + h (h = min(spacing / 2, 5 m), clamped to the route's ends), which follows
the road through a bend without the kinks of single segments. A lateral offset (metres, left of the travel
direction +: the ego frame's y) moves the pose sideways, for lane changes: the route's per-point offsets
(``Route.lateral_offset_m``, linear in s between points) plus a constant one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .local_frame import LocalFrame
from .route_input import Route

MAX_HEADING_CHORD_M = 5.0


@dataclass(frozen=True)
class RoutePoses:
    """N poses along a route (arrays [N], float64)."""

    frame: LocalFrame
    s_m: np.ndarray  # arc length along the route
    x_m: np.ndarray  # local frame (after the lateral offset)
    y_m: np.ndarray
    heading_local_rad: np.ndarray  # from the local grid's x axis, counter-clockwise
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    heading_enu_rad: np.ndarray  # from true east, counter-clockwise
    lateral_offset_m: np.ndarray
    length_m: float  # the route's length

    def __len__(self) -> int:
        return len(self.s_m)


def route_xy(route: Route, frame: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    """(xy [N, 2] local metres, s [N] cumulative arc length) of the route's points."""
    xy = np.stack(frame.to_local(route.lat_deg, route.lon_deg), axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    return xy, s


def sample_poses(route: Route, spacing_m: float = 10.0, lateral_offset_m: float = 0.0) -> RoutePoses:
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise ConfigError(f"--spacing-m must be a positive number of metres, got {spacing_m}")
    if not math.isfinite(lateral_offset_m):
        raise ConfigError(f"--lateral-offset-m must be a number of metres, got {lateral_offset_m}")
    frame = LocalFrame.around(route.lat_deg, route.lon_deg)
    xy, s = route_xy(route, frame)
    length = float(s[-1])
    s_k = np.arange(int(math.floor((length + 1e-3) / spacing_m)) + 1) * spacing_m  # a last pose within 1 mm counts
    h = min(spacing_m / 2, MAX_HEADING_CHORD_M)

    def at(q: np.ndarray) -> np.ndarray:
        q = np.clip(q, 0.0, length)
        return np.stack([np.interp(q, s, xy[:, 0]), np.interp(q, s, xy[:, 1])], axis=1)

    centre, ahead, behind = at(s_k), at(s_k + h), at(s_k - h)
    d = ahead - behind
    heading = np.arctan2(d[:, 1], d[:, 0])
    offset = np.interp(s_k, s, route.lateral_offset_m) + lateral_offset_m
    pos = centre + offset[:, None] * np.stack([-np.sin(heading), np.cos(heading)], axis=1)
    lat, lon = frame.to_wgs84(pos[:, 0], pos[:, 1])
    lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
    enu = np.array([frame.heading_enu_rad(float(t), float(a), float(o)) for t, a, o in zip(heading, lat, lon)])
    enu = np.arctan2(np.sin(enu), np.cos(enu))
    return RoutePoses(frame, s_k, pos[:, 0], pos[:, 1], heading, lat, lon, enu, offset, length)
