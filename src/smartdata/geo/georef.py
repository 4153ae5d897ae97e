"""City frame ↔ WGS84 and city heading ↔ ENU heading, with pyproj.

city (x, y) → UTM (E, N) = (x + E0, y + N0) → (lat, lon) by the inverse UTM projection of the city's zone.

Headings: the city x axis is UTM grid east, not true east. True north lies γ counter-clockwise from grid
north, γ being the meridian (grid) convergence at the point (+0.63° in Austin, −1.3° in Washington).
A heading ψ measured from grid east is therefore ``ψ − γ`` measured from true east:
``heading_enu_rad = city_heading_rad − γ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Proj, Transformer

from .cities import City, city_from_any


@lru_cache(maxsize=None)
def _utm_crs(zone: int) -> CRS:
    return CRS.from_dict({"proj": "utm", "zone": zone, "ellps": "WGS84", "datum": "WGS84", "units": "m"})


@dataclass(frozen=True)
class CityGeoref:
    """Exact projections between one AV2 city frame and WGS84."""

    city: City
    _to_wgs84: Transformer = field(init=False, repr=False, compare=False)
    _from_wgs84: Transformer = field(init=False, repr=False, compare=False)
    _proj: Proj = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = _utm_crs(self.city.utm_zone)
        object.__setattr__(self, "_to_wgs84", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))
        object.__setattr__(self, "_from_wgs84", Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_proj", Proj(crs))

    @classmethod
    def for_city(cls, city: str | City) -> "CityGeoref":
        return _georef_cached(city if isinstance(city, str) else city.code)

    def city_to_wgs84(self, x_m: npt.ArrayLike, y_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """City metres → (lat_deg, lon_deg); scalars or arrays."""
        lon, lat = self._to_wgs84.transform(
            np.asarray(x_m, dtype=np.float64) + self.city.origin_easting_m,
            np.asarray(y_m, dtype=np.float64) + self.city.origin_northing_m,
        )
        return lat, lon

    def wgs84_to_city(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat_deg, lon_deg) → city metres (x_m, y_m)."""
        e, n = self._from_wgs84.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return e - self.city.origin_easting_m, n - self.city.origin_northing_m

    def convergence_rad(self, lat_deg: float, lon_deg: float) -> float:
        """Meridian convergence γ at a point: true north is γ counter-clockwise from grid north."""
        factors = self._proj.get_factors(lon_deg, lat_deg)
        return math.radians(float(factors.meridian_convergence))

    def city_heading_to_enu(self, city_heading_rad: float, lat_deg: float, lon_deg: float) -> float:
        return wrap_angle_rad(city_heading_rad - self.convergence_rad(lat_deg, lon_deg))

    def enu_heading_to_city(self, heading_enu_rad: float, lat_deg: float, lon_deg: float) -> float:
        return wrap_angle_rad(heading_enu_rad + self.convergence_rad(lat_deg, lon_deg))


@lru_cache(maxsize=None)
def _georef_cached(city: str) -> CityGeoref:
    return CityGeoref(city_from_any(city))


def wrap_angle_rad(angle_rad: float) -> float:
    """Wrap to (−π, π]."""
    a = math.fmod(angle_rad + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi
