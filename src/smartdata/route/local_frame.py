"""A route's local metric frame: a transverse Mercator projection centred on the route (WGS84 ellipsoid).

x east and y north of the grid, metres; scale error < 2·10⁻⁵ within 30 km of the centre (< 1 mm across a crop).
Headings: the grid's north lies γ (the meridian convergence at the point) counter-clockwise of true north, so a
heading measured from grid east is ``heading_local_rad = heading_enu_rad + γ`` (as in ``RegionalSDIndex``).
The frame is stored by its centre (two floats), so a reader rebuilds exactly the same projection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Proj, Transformer


@dataclass(frozen=True)
class LocalFrame:
    lat0_deg: float
    lon0_deg: float
    _fwd: Transformer = field(init=False, repr=False, compare=False)
    _inv: Transformer = field(init=False, repr=False, compare=False)
    _proj: Proj = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = CRS.from_dict(
            {"proj": "tmerc", "lat_0": self.lat0_deg, "lon_0": self.lon0_deg, "k": 1, "x_0": 0, "y_0": 0,
             "ellps": "WGS84", "units": "m"}
        )  # fmt: skip
        object.__setattr__(self, "_fwd", Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_inv", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))
        object.__setattr__(self, "_proj", Proj(crs))

    @classmethod
    def around(cls, lat_deg: np.ndarray, lon_deg: np.ndarray) -> "LocalFrame":
        """Centred on the middle of the points' bounding box."""
        return cls(float((np.min(lat_deg) + np.max(lat_deg)) / 2), float((np.min(lon_deg) + np.max(lon_deg)) / 2))

    def to_local(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) degrees → (x_m, y_m); scalars or arrays."""
        return self._fwd.transform(np.asarray(lon_deg, np.float64), np.asarray(lat_deg, np.float64))

    def to_wgs84(self, x_m: npt.ArrayLike, y_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(x_m, y_m) → (lat_deg, lon_deg)."""
        lon, lat = self._inv.transform(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64))
        return lat, lon

    def convergence_rad(self, lat_deg: float, lon_deg: float) -> float:
        """γ at a point: ``heading_local_rad = heading_enu_rad + γ``."""
        return math.radians(float(self._proj.get_factors(lon_deg, lat_deg).meridian_convergence))

    def heading_local_rad(self, heading_enu_rad: float, lat_deg: float, lon_deg: float) -> float:
        return heading_enu_rad + self.convergence_rad(lat_deg, lon_deg)

    def heading_enu_rad(self, heading_local_rad: float, lat_deg: float, lon_deg: float) -> float:
        return heading_local_rad - self.convergence_rad(lat_deg, lon_deg)
