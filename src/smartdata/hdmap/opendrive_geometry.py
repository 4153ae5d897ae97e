"""OpenDRIVE reference lines: the planView geometries and the cubic polynomials along s.

Each geometry starts at (x, y) with heading ``hdg`` and covers ``length`` metres of arc length. In its local
frame (origin at the start, u along the start heading, v to the left) the curve is:

- line: (ds, 0), heading 0.
- arc (curvature k): (sin(k·ds)/k, (1 − cos(k·ds))/k), heading k·ds.
- spiral (curvature linear in s from k0 to k1, an Euler spiral / clothoid): with c = (k1 − k0)/L the curve is a
  piece of the standard clothoid P(t) = (a·C(t/a), sign(c)·a·S(t/a)), a = √(π/|c|), heading c·t²/2 (C, S the
  Fresnel integrals, ``scipy.special.fresnel``), from t0 = k0/c to t0 + L, moved so that P(t0) is the origin with
  heading 0.
- poly3: v(u) = a + b·u + c·u² + d·u³ along u; heading atan(v′(u)).
- paramPoly3: u(p), v(p) cubic in p, p ∈ [0, L] (``pRange="arcLength"``) or [0, 1] (``"normalized"``);
  heading atan2(v′, u′).

For the two polynomial curves ds is arc length: the parameter at ds is found by integrating the speed
(trapezoid rule on a grid of at most 5 cm) and interpolating.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import fresnel

_STRAIGHT_EPS = 1e-12  # curvature (rate) below this is treated as 0
_PARAM_GRID_M = 0.05

Curve = tuple[np.ndarray, np.ndarray, np.ndarray]  # (u, v, heading) or (x, y, heading) at each ds
UV = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]  # a parametric curve (or its derivative) at p


@dataclass(frozen=True)
class Poly3:
    """``a + b·ds + c·ds² + d·ds³`` valid from ``s_m`` on (ds = s − s_m)."""

    s_m: float
    a: float
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0

    def value(self, ds: np.ndarray) -> np.ndarray:
        return self.a + ds * (self.b + ds * (self.c + ds * self.d))


def piecewise_poly3(records: list[Poly3], s_m: npt.ArrayLike, default: float = 0.0) -> np.ndarray:
    """The record that starts last at or before each s, evaluated there (``default`` before the first)."""
    s = np.asarray(s_m, dtype=np.float64)
    if not records:
        return np.full(s.shape, default)
    starts = np.array([r.s_m for r in records])
    idx = np.searchsorted(starts, s, side="right") - 1
    out = np.full(s.shape, default)
    for i, r in enumerate(records):
        sel = idx == i
        out[sel] = r.value(s[sel] - r.s_m)
    if records[0].s_m <= 0.0:  # s before 0 by rounding
        out[idx < 0] = records[0].value(s[idx < 0] - records[0].s_m)
    return out


def _line(ds: np.ndarray) -> Curve:
    return ds, np.zeros_like(ds), np.zeros_like(ds)


def _arc(k: float, ds: np.ndarray) -> Curve:
    if abs(k) < _STRAIGHT_EPS:
        return _line(ds)
    return np.sin(k * ds) / k, (1.0 - np.cos(k * ds)) / k, k * ds


def _clothoid(t: np.ndarray, c: float) -> Curve:
    a = math.sqrt(math.pi / abs(c))
    s_f, c_f = fresnel(t / a)
    return a * c_f, math.copysign(a, c) * s_f, 0.5 * c * t * t


def _spiral(k0: float, k1: float, length_m: float, ds: np.ndarray) -> Curve:
    c = (k1 - k0) / length_m if length_m > 0 else 0.0
    if abs(c) < _STRAIGHT_EPS:
        return _arc(k0, ds)
    t0 = k0 / c
    x0, y0, h0 = _clothoid(np.array(t0), c)
    x, y, h = _clothoid(t0 + ds, c)
    co, si = math.cos(-float(h0)), math.sin(-float(h0))
    dx, dy = x - x0, y - y0
    return co * dx - si * dy, si * dx + co * dy, h - h0


def _by_arc_length(p_max: float, length_m: float, ds: np.ndarray, uv: UV, duv: UV) -> Curve:
    """Evaluate a parametric curve at arc lengths ``ds`` (p ∈ [0, p_max], total arc ≈ length_m)."""
    n = max(64, int(math.ceil(max(length_m, 1e-3) / _PARAM_GRID_M))) + 1
    p = np.linspace(0.0, p_max, n)
    du, dv = duv(p)
    speed = np.hypot(du, dv)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(p))])
    q = np.interp(np.clip(ds, 0.0, arc[-1]), arc, p)
    u, v = uv(q)
    du, dv = duv(q)
    return u, v, np.arctan2(dv, du)


def _poly3(a: float, b: float, c: float, d: float, length_m: float, ds: np.ndarray) -> Curve:
    return _by_arc_length(
        length_m,
        length_m,
        ds,
        lambda u: (u, a + u * (b + u * (c + u * d))),
        lambda u: (np.ones_like(u), b + u * (2 * c + 3 * d * u)),
    )


def _param_poly3(coeffs: tuple[float, ...], normalized: bool, length_m: float, ds: np.ndarray) -> Curve:
    au, bu, cu, du_, av, bv, cv, dv_ = coeffs
    return _by_arc_length(
        1.0 if normalized else length_m,
        length_m,
        ds,
        lambda p: (au + p * (bu + p * (cu + p * du_)), av + p * (bv + p * (cv + p * dv_))),
        lambda p: (bu + p * (2 * cu + 3 * du_ * p), bv + p * (2 * cv + 3 * dv_ * p)),
    )


GEOMETRY_KINDS = ("line", "arc", "spiral", "poly3", "paramPoly3")


@dataclass(frozen=True)
class PlanGeometry:
    """One ``<geometry>`` of a road's planView."""

    s_m: float
    x_m: float
    y_m: float
    hdg_rad: float
    length_m: float
    kind: str  # one of GEOMETRY_KINDS
    # arc (k,), spiral (k0, k1), poly3 (a, b, c, d), paramPoly3 (aU…dU, aV…dV, 1.0 if normalized else 0.0)
    params: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in GEOMETRY_KINDS:
            raise ValueError(f"unknown planView geometry <{self.kind}>")
        if not (self.length_m >= 0 and math.isfinite(self.length_m)):
            raise ValueError(f"geometry at s={self.s_m} has length {self.length_m}")

    def local(self, ds: npt.ArrayLike) -> Curve:
        """(u, v, heading) in the geometry's own frame at arc lengths ``ds`` from its start."""
        s = np.asarray(ds, dtype=np.float64)
        if self.kind == "line":
            return _line(s)
        if self.kind == "arc":
            return _arc(self.params[0], s)
        if self.kind == "spiral":
            return _spiral(self.params[0], self.params[1], self.length_m, s)
        if self.kind == "poly3":
            a, b, c, d = self.params[:4]
            return _poly3(a, b, c, d, self.length_m, s)
        return _param_poly3(tuple(self.params[:8]), bool(self.params[8]), self.length_m, s)

    def evaluate(self, ds: npt.ArrayLike) -> Curve:
        """(x, y, heading) in the map frame at arc lengths ``ds`` from the start of this geometry."""
        u, v, h = self.local(ds)
        c, s = math.cos(self.hdg_rad), math.sin(self.hdg_rad)
        return self.x_m + c * u - s * v, self.y_m + s * u + c * v, self.hdg_rad + h


@dataclass(frozen=True)
class ReferenceLine:
    """A road's planView: geometries in order of s."""

    geometries: tuple[PlanGeometry, ...]

    def __post_init__(self) -> None:
        if not self.geometries:
            raise ValueError("the planView has no geometry")

    def evaluate(self, s_m: npt.ArrayLike) -> Curve:
        s = np.atleast_1d(np.asarray(s_m, dtype=np.float64))
        starts = np.array([g.s_m for g in self.geometries])
        idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(starts) - 1)
        x, y, h = np.empty_like(s), np.empty_like(s), np.empty_like(s)
        for i, g in enumerate(self.geometries):
            sel = idx == i
            if sel.any():
                x[sel], y[sel], h[sel] = g.evaluate(np.clip(s[sel] - g.s_m, 0.0, g.length_m))
        return x, y, h
