"""Ego frame ↔ WGS84 around one pose, exactly: geodesic polar coordinates on the WGS84 ellipsoid.

An ego point (x, y) is first turned into local east/north metres by the ENU heading h
(east = x·cos h − y·sin h, north = x·sin h + y·cos h), then carried along the geodesic from the ego with
azimuth atan2(east, north) and length hypot(east, north). Within the 56 m of a crop this agrees with a
local tangent plane to far below a millimetre, and needs no per-frame projection object.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from pyproj import Geod

_GEOD = Geod(ellps="WGS84")


def ego_to_lonlat(
    x_m: npt.ArrayLike, y_m: npt.ArrayLike, lat_deg: float, lon_deg: float, heading_enu_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    x = np.atleast_1d(np.asarray(x_m, dtype=np.float64))
    y = np.atleast_1d(np.asarray(y_m, dtype=np.float64))
    c, s = np.cos(heading_enu_rad), np.sin(heading_enu_rad)
    east, north = x * c - y * s, x * s + y * c
    az = np.degrees(np.arctan2(east, north))
    dist = np.hypot(east, north)
    lon, lat, _ = _GEOD.fwd(np.full_like(x, lon_deg), np.full_like(x, lat_deg), az, dist)
    return np.asarray(lon), np.asarray(lat)


def lonlat_to_ego(
    lon_deg: npt.ArrayLike, lat_deg: npt.ArrayLike, ego_lat_deg: float, ego_lon_deg: float, heading_enu_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    lon = np.atleast_1d(np.asarray(lon_deg, dtype=np.float64))
    lat = np.atleast_1d(np.asarray(lat_deg, dtype=np.float64))
    az, _, dist = _GEOD.inv(np.full_like(lon, ego_lon_deg), np.full_like(lon, ego_lat_deg), lon, lat)
    az = np.radians(np.asarray(az))
    east, north = dist * np.sin(az), dist * np.cos(az)
    c, s = np.cos(heading_enu_rad), np.sin(heading_enu_rad)
    return east * c + north * s, -east * s + north * c
