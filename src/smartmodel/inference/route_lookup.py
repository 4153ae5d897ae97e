"""The prior here, now: the nearest precomputed pose of a route-prior file, warped into the current ego frame.

No torch: NumPy and pyproj only, so it runs on a vehicle's computer next to any online model.

Nearest pose: the query (lat, lon) is projected into the route's local frame (``smartdata.route.local_frame``);
among the poses within ``max_distance_m`` the nearest one whose heading differs from the query's by less than
90° is taken (the nearest one at all when none does); with none within reach, ``NoPriorNearby`` says how far the
route is.

Warp (pose P stored, query ego E; both ``(x, y, θ)`` in the local frame, θ = ENU heading + convergence): a point
q in E's ego frame is ``q_P = R(θ_E − θ_P) q + R(θ_P)ᵀ (t_E − t_P)`` in P's. Lane points go the other way,
``q = R(θ_E − θ_P)ᵀ (q_P − R(θ_P)ᵀ (t_E − t_P))`` (z unchanged; lanes are not clipped to the region, so
parts beyond it stay, for the caller to cut). BEV cells: each cell centre of E's grid (DESIGN.md convention:
x = 50 − (r + ½)·res, y = 25 − (c + ½)·res) is mapped into P's grid and sampled there (bilinear, or nearest);
cells whose centre falls outside P's grid are ``valid = False`` and hold zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from smartdata.route.local_frame import LocalFrame

from ..errors import SmartModelError
from .route_file import PoseRecord, RouteFile

if TYPE_CHECKING:  # the evaluator is imported where it is used
    from ..evaluation.frame_data import LaneSet

DEFAULT_MAX_DISTANCE_M = 25.0  # a quarter of the crop's length: at most a quarter of the grid falls outside


class NoPriorNearby(SmartModelError):
    """The query is farther than ``max_distance_m`` from every precomputed pose."""


@dataclass(frozen=True)
class RoutePrior:
    """The prior at a query pose, in the query's ego frame."""

    frame_id: str  # the precomputed pose it came from (``<route_id>_<k:05d>``)
    pose_row: int  # its row in the route file
    distance_m: float  # from the query position to that pose
    heading_diff_rad: float  # query heading − pose heading, wrapped to (−π, π]
    lane_points: np.ndarray  # [N, P, 3] float32, the query's ego frame
    lane_confidence: np.ndarray  # [N] float32
    topology: np.ndarray  # [N, N] float32
    features: np.ndarray | None  # [D, H, W] float32, zeros where not valid (None: lanes only)
    valid: np.ndarray | None  # [H, W] bool: the cell's centre lies inside the pose's grid

    def lane_set(self) -> LaneSet:
        """The lanes as the evaluator's ``LaneSet`` (predictions)."""
        from ..evaluation.frame_data import LaneSet

        return LaneSet.from_arrays(self.frame_id, self.lane_points, self.topology, self.lane_confidence)


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class RoutePriors:
    """A route-prior file opened for lookups (footer and pose table in memory; one record read per lookup)."""

    def __init__(self, path: str | Path, max_distance_m: float = DEFAULT_MAX_DISTANCE_M) -> None:
        self.file = RouteFile(path)
        self.max_distance_m = max_distance_m
        lf = self.file.footer["local_frame"]
        self.frame = LocalFrame(lf["lat0_deg"], lf["lon0_deg"])
        p = self.file.poses
        self._xy = np.stack([p["x_m"], p["y_m"]], axis=1).astype(np.float64)
        self._theta = np.asarray(p["heading_local_rad"], np.float64)
        g = self.file.footer["grid"]
        self.grid_hw = (int(g["bev_h"]), int(g["bev_w"]))  # the model's grid, what a lookup returns
        self.x_max_m, self.y_max_m = float(g["x_max_m"]), float(g["y_max_m"])
        h, w = self.grid_hw
        self.res_m = (2 * self.x_max_m / h, 2 * self.y_max_m / w)
        r, c = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
        self._cells = np.stack([self.x_max_m - r.ravel() * self.res_m[0], self.y_max_m - c.ravel() * self.res_m[1]])

    @classmethod
    def open(cls, path: str | Path, max_distance_m: float = DEFAULT_MAX_DISTANCE_M) -> "RoutePriors":
        return cls(path, max_distance_m)

    def __len__(self) -> int:
        return len(self.file)

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> "RoutePriors":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def local_pose(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> tuple[float, float, float]:
        x, y = self.frame.to_local(lat_deg, lon_deg)
        return float(x), float(y), self.frame.heading_local_rad(heading_enu_rad, lat_deg, lon_deg)

    def nearest(
        self, lat_deg: float, lon_deg: float, heading_enu_rad: float, max_distance_m: float | None = None
    ) -> tuple[int, float, tuple[float, float, float]]:
        """(row, distance_m, (x, y, θ) of the query in the local frame); ``NoPriorNearby`` beyond reach."""
        reach = self.max_distance_m if max_distance_m is None else max_distance_m
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and math.isfinite(heading_enu_rad)):
            raise NoPriorNearby(f"the query pose ({lat_deg}, {lon_deg}, {heading_enu_rad}) is not finite")
        q = self.local_pose(lat_deg, lon_deg, heading_enu_rad)
        if not len(self._xy):
            raise NoPriorNearby(f"{self.file.path}: the route-prior file holds no pose")
        d = np.hypot(self._xy[:, 0] - q[0], self._xy[:, 1] - q[1])
        turned = np.abs(np.angle(np.exp(1j * (self._theta - q[2])))) >= math.pi / 2
        near = d <= reach
        if not near.any():
            k = int(np.argmin(d))
            raise NoPriorNearby(
                f"no prior within {reach:g} m of lat {lat_deg:.6f}, lon {lon_deg:.6f}: the nearest precomputed pose "
                f"({self.file.frame_id(k)}, s = {float(self.file.poses[k]['s_m']):.0f} m along the route) is "
                f"{float(d[k]):.0f} m away; precompute a route through here (smart priors route) or raise "
                "max_distance_m"
            )
        cost = np.where(near, d + np.where(turned, 1e9, 0.0), np.inf)
        k = int(np.argmin(cost))
        return k, float(d[k]), q

    def at(
        self,
        lat_deg: float,
        lon_deg: float,
        heading_enu_rad: float,
        features: bool = True,
        max_distance_m: float | None = None,
        interpolation: str = "bilinear",
    ) -> RoutePrior:
        """The prior of the nearest precomputed pose, warped into the ego frame at (lat, lon, ENU heading)."""
        if interpolation not in ("bilinear", "nearest"):
            raise ValueError(f"interpolation must be bilinear or nearest, got {interpolation!r}")
        k, dist, q = self.nearest(lat_deg, lon_deg, heading_enu_rad, max_distance_m)
        rec = self.file.record(k, features=features)
        rot, t = self._relative(k, q)
        pts = rec.lane_points.astype(np.float32).copy()
        if len(pts):
            pts[..., :2] = ((pts[..., :2] - t) @ rot).astype(np.float32)  # R(Δ)ᵀ (q_P − t): row vectors
        feats = valid = None
        if features:
            feats, valid = self._warp_features(rec, rot, t, interpolation)
        return RoutePrior(
            self.file.frame_id(k),
            k,
            dist,
            _wrap(q[2] - self._theta[k]),
            pts,
            np.asarray(rec.lane_confidence, np.float32),
            np.asarray(rec.topology, np.float32),
            feats,
            valid,
        )

    def _relative(self, k: int, q: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        """(R(θ_E − θ_P) [2, 2], t = R(θ_P)ᵀ (t_E − t_P) [2]): the query's ego frame → the pose's."""
        dth = q[2] - self._theta[k]
        c, s = math.cos(dth), math.sin(dth)
        cp, sp = math.cos(self._theta[k]), math.sin(self._theta[k])
        dx, dy = q[0] - self._xy[k, 0], q[1] - self._xy[k, 1]
        return np.array([[c, -s], [s, c]]), np.array([cp * dx + sp * dy, -sp * dx + cp * dy])

    def _warp_features(
        self, rec: PoseRecord, rot: np.ndarray, t: np.ndarray, interpolation: str
    ) -> tuple[np.ndarray, np.ndarray]:
        assert rec.features is not None, "a record read with its features"
        d, sh, sw = rec.features.shape
        h, w = self.grid_hw
        xy = rot @ self._cells + t[:, None]  # [2, H·W] in the pose's ego frame
        res_r, res_c = 2 * self.x_max_m / sh, 2 * self.y_max_m / sw  # the stored grid (maybe pooled)
        r = (self.x_max_m - xy[0]) / res_r - 0.5
        c = (self.y_max_m - xy[1]) / res_c - 0.5
        valid = (r >= -0.5) & (r <= sh - 0.5) & (c >= -0.5) & (c <= sw - 0.5)
        flat = rec.features.reshape(d, sh * sw)
        if interpolation == "nearest":
            idx = np.clip(np.rint(r), 0, sh - 1).astype(np.intp) * sw + np.clip(np.rint(c), 0, sw - 1).astype(np.intp)
            out = flat[:, idx].astype(np.float32)
        else:
            r0, c0 = np.floor(r), np.floor(c)
            fr, fc = (r - r0).astype(np.float32), (c - c0).astype(np.float32)
            r0i, c0i = np.clip(r0, 0, sh - 1).astype(np.intp), np.clip(c0, 0, sw - 1).astype(np.intp)
            r1i, c1i = np.clip(r0 + 1, 0, sh - 1).astype(np.intp), np.clip(c0 + 1, 0, sw - 1).astype(np.intp)
            out = (
                flat[:, r0i * sw + c0i] * ((1 - fr) * (1 - fc))
                + flat[:, r0i * sw + c1i] * ((1 - fr) * fc)
                + flat[:, r1i * sw + c0i] * (fr * (1 - fc))
                + flat[:, r1i * sw + c1i] * (fr * fc)
            ).astype(np.float32)
        if rec.scale is not None:
            out *= rec.scale[:, None]
        out[:, ~valid] = 0.0
        return out.reshape(d, h, w), valid.reshape(h, w)
