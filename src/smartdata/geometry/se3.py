"""SE(3): rigid transforms from scalar-first quaternions, as in Argoverse 2 sensor-log poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def quat_wxyz_to_rotation(qw: float, qx: float, qy: float, qz: float) -> np.ndarray:
    """Rotation matrix ``[3, 3]`` of a (normalised) scalar-first quaternion ``(w, x, y, z)``."""
    q = np.array([qw, qx, qy, qz], dtype=np.float64)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"quaternion {q.tolist()} has no direction")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class SE3:
    """``p_dst = rotation · p_src + translation_m`` (rotation ``[3, 3]``, translation ``[3]``)."""

    rotation: np.ndarray
    translation_m: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.rotation) != (3, 3) or np.shape(self.translation_m) != (3,):
            raise ValueError("SE3 needs a [3, 3] rotation and a [3] translation")

    @property
    def yaw_rad(self) -> float:
        """Heading of the source x axis in the destination frame, counter-clockwise from dst x."""
        return float(np.arctan2(self.rotation[1, 0], self.rotation[0, 0]))

    def transform_points(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=np.float64) @ self.rotation.T + self.translation_m

    def inverse(self) -> "SE3":
        r_t = self.rotation.T
        return SE3(r_t, -r_t @ self.translation_m)
