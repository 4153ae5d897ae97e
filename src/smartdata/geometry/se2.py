"""SE(2): planar rigid transforms ``dst_SE2_src`` mapping points of frame *src* into frame *dst*.

``p_dst = R(theta) · p_src + t`` with ``R(theta) = [[cos, -sin], [sin, cos]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SE2:
    """A planar pose: rotation ``theta_rad`` (counter-clockwise) and translation ``(tx_m, ty_m)``."""

    theta_rad: float
    tx_m: float
    ty_m: float

    @property
    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.theta_rad), np.sin(self.theta_rad)
        return np.array([[c, -s], [s, c]])

    def transform_points(self, points_xy: np.ndarray) -> np.ndarray:
        """Map ``[N, 2]`` (or ``[N, 3]``, z passes through) points from *src* into *dst*."""
        pts = np.asarray(points_xy, dtype=np.float64)
        out = pts.copy()
        out[..., :2] = pts[..., :2] @ self.rotation.T + np.array([self.tx_m, self.ty_m])
        return out

    def inverse(self) -> "SE2":
        c, s = np.cos(self.theta_rad), np.sin(self.theta_rad)
        tx = -(c * self.tx_m + s * self.ty_m)
        ty = -(-s * self.tx_m + c * self.ty_m)
        return SE2(-self.theta_rad, float(tx), float(ty))

    def compose(self, other: "SE2") -> "SE2":
        """``self ∘ other``: first *other*, then *self*."""
        t = self.rotation @ np.array([other.tx_m, other.ty_m]) + np.array([self.tx_m, self.ty_m])
        return SE2(self.theta_rad + other.theta_rad, float(t[0]), float(t[1]))
