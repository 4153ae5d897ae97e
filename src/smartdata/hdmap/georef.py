"""A map's local metric frame ↔ WGS84, through the map's own projection (pyproj).

local (x, y) → projected (E, N) = R(offset_heading_rad) · (x, y) + (offset_x_m, offset_y_m) → (lat, lon)
by the inverse of the projected CRS. Lanelet2 maps (WGS84 nodes) get a local transverse Mercator centred
on the map; OpenDRIVE maps use the header's ``geoReference`` (and ``offset``); Apollo maps the header's
``projection``.

Headings: the local x axis is not true east (grid convergence, and the offset rotation). The direction of
true north in the local frame is measured by projecting a point and a point a little to its north, so
``heading_enu_rad = local_heading_rad − (north_local_rad − π/2)`` holds for any projection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError

from ..geo.georef import wrap_angle_rad

_NORTH_STEP_DEG = 1e-5  # about 1.1 m


def projected_crs(text: str) -> CRS:
    """A projected CRS from a PROJ string, WKT or ``EPSG:<code>``; ValueError when it is not one."""
    try:
        crs = CRS.from_user_input(text.strip())
    except CRSError as exc:
        raise ValueError(f"not a valid PROJ/WKT/EPSG definition {text.strip()[:80]!r} ({exc})") from None
    if not crs.is_projected:
        raise ValueError(f"{text.strip()[:80]!r} is not a projected (metric) CRS")
    return crs


@dataclass(frozen=True)
class MapGeoref:
    """Exact projections between one map's local frame (metres) and WGS84."""

    crs_text: str  # PROJ string, WKT or EPSG code of the projected CRS
    offset_x_m: float = 0.0
    offset_y_m: float = 0.0
    offset_heading_rad: float = 0.0
    _to_wgs84: Transformer = field(init=False, repr=False, compare=False)
    _from_wgs84: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = projected_crs(self.crs_text)
        object.__setattr__(self, "_to_wgs84", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))
        object.__setattr__(self, "_from_wgs84", Transformer.from_crs("EPSG:4326", crs, always_xy=True))

    @classmethod
    def local_tmerc(cls, lat0_deg: float, lon0_deg: float) -> "MapGeoref":
        """A transverse Mercator frame with origin at (lat0, lon0), scale 1, on WGS84."""
        return cls(
            f"+proj=tmerc +lat_0={lat0_deg:.9f} +lon_0={lon0_deg:.9f} +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
        )

    def local_to_wgs84(self, x_m: npt.ArrayLike, y_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Local metres → (lat_deg, lon_deg); scalars or arrays."""
        x, y = np.asarray(x_m, dtype=np.float64), np.asarray(y_m, dtype=np.float64)
        c, s = math.cos(self.offset_heading_rad), math.sin(self.offset_heading_rad)
        lon, lat = self._to_wgs84.transform(c * x - s * y + self.offset_x_m, s * x + c * y + self.offset_y_m)
        return lat, lon

    def wgs84_to_local(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat_deg, lon_deg) → local metres (x_m, y_m)."""
        e, n = self._from_wgs84.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        e, n = e - self.offset_x_m, n - self.offset_y_m
        c, s = math.cos(self.offset_heading_rad), math.sin(self.offset_heading_rad)
        return c * e + s * n, -s * e + c * n

    def north_local_rad(self, lat_deg: float, lon_deg: float) -> float:
        """Direction of true north in the local frame, counter-clockwise from local x."""
        x, y = self.wgs84_to_local(np.array([lat_deg, lat_deg + _NORTH_STEP_DEG]), np.array([lon_deg, lon_deg]))
        return math.atan2(float(y[1] - y[0]), float(x[1] - x[0]))

    def local_heading_to_enu(self, heading_rad: float, lat_deg: float, lon_deg: float) -> float:
        return wrap_angle_rad(heading_rad - (self.north_local_rad(lat_deg, lon_deg) - math.pi / 2))

    def enu_heading_to_local(self, heading_enu_rad: float, lat_deg: float, lon_deg: float) -> float:
        return wrap_angle_rad(heading_enu_rad + (self.north_local_rad(lat_deg, lon_deg) - math.pi / 2))

    def to_json(self) -> dict:
        return {
            "crs": self.crs_text,
            "offset_x_m": self.offset_x_m,
            "offset_y_m": self.offset_y_m,
            "offset_heading_rad": self.offset_heading_rad,
        }
