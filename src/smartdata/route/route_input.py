"""Reading a route: a GPX track (``.gpx``), a GeoJSON LineString (``.geojson`` / ``.json``) or a CSV of lat/lon
(``.csv``), into one validated polyline of WGS84 points.

* GPX: every ``<trkpt lat= lon=>`` of every track segment in order (``<rtept>`` when there is no track).
* GeoJSON: a LineString geometry, a Feature holding one, or a FeatureCollection with exactly one LineString
  feature; coordinates are ``[lon, lat(, z)]`` as RFC 7946 says.
* CSV: a header naming the latitude column (``lat``, ``lat_deg``, ``latitude``) and the longitude column (``lon``,
  ``lng``, ``lon_deg``, ``longitude``), optionally ``lateral_offset_m`` (metres to the left of the route, e.g. a
  lane change); or no header and two columns lat, lon.

Validation (one line each, naming the file and what to change): no points, a point with invalid coordinates
(NaN, latitude beyond web mercator's ±85.05°, longitude beyond ±180°), fewer than two distinct points, a route
that crosses itself (split it at the crossing: a pose there would be ambiguous). Consecutive duplicate points
(closer than 1 cm) are dropped.
"""

from __future__ import annotations

import csv
import io
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from ..errors import ConfigError, InputFileError
from ..geo.coordinates import check_lat_lon
from .local_frame import LocalFrame

LAT_NAMES = ("lat", "lat_deg", "latitude")
LON_NAMES = ("lon", "lng", "lon_deg", "longitude")
OFFSET_NAME = "lateral_offset_m"
MIN_STEP_M = 0.01  # consecutive points closer than this are one point


class RouteError(InputFileError):
    """A route file that cannot be read as a route (format, coordinates, shape)."""


@dataclass(frozen=True)
class Route:
    """A route's points in travel order: WGS84 degrees, and the lateral offset at each point (metres, left +)."""

    name: str  # the file name (never a user's absolute path)
    lat_deg: np.ndarray  # [N] float64
    lon_deg: np.ndarray  # [N] float64
    lateral_offset_m: np.ndarray  # [N] float64 (zeros unless the CSV has the column)

    def __post_init__(self) -> None:
        n = len(self.lat_deg)
        if self.lon_deg.shape != (n,) or self.lateral_offset_m.shape != (n,):
            raise ValueError("lat_deg, lon_deg and lateral_offset_m must all be [N]")

    def __len__(self) -> int:
        return len(self.lat_deg)


def read_route(path: str | Path) -> Route:
    """The validated route in ``path`` (``RouteError`` with one line naming the problem)."""
    p = Path(path)
    if not p.is_file():
        raise RouteError(p, "route file not found (give a .gpx track, a .geojson LineString or a .csv of lat,lon)")
    suffix = p.suffix.lower()
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise RouteError(p, f"cannot read the route as text ({type(exc).__name__})") from None
    if suffix == ".gpx":
        lat, lon, off = _gpx(p, text)
    elif suffix in (".geojson", ".json"):
        lat, lon, off = _geojson(p, text)
    elif suffix in (".csv", ".txt"):
        lat, lon, off = _csv(p, text)
    else:
        raise RouteError(p, f"unknown route format {suffix!r}: give a .gpx track, a .geojson LineString or a .csv")
    return validated_route(p, lat, lon, off)


def validated_route(path: Path, lat: list[float], lon: list[float], offset: list[float] | None = None) -> Route:
    if not lat:
        raise RouteError(path, "the route has no points; a route needs at least two (lat, lon) points")
    for i, (la, lo) in enumerate(zip(lat, lon)):
        try:
            check_lat_lon(la, lo, f"point {i}")
        except ConfigError as exc:
            raise RouteError(path, f"{exc}; fix or remove that point") from None
    lat_a, lon_a = np.asarray(lat, np.float64), np.asarray(lon, np.float64)
    off_a = np.zeros(len(lat_a)) if offset is None else np.asarray(offset, np.float64)
    if not np.all(np.isfinite(off_a)):
        i = int(np.nonzero(~np.isfinite(off_a))[0][0])
        raise RouteError(path, f"point {i} has a non-numeric {OFFSET_NAME}; give metres (left of the route +)")
    frame = LocalFrame.around(lat_a, lon_a)
    xy = np.stack(frame.to_local(lat_a, lon_a), axis=1)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) >= MIN_STEP_M])
    if keep.sum() < 2:
        raise RouteError(
            path, f"the route has {int(keep.sum())} distinct point; a route needs at least two distinct points"
        )
    xy = xy[keep]
    crossing = _first_crossing(xy)
    if crossing is not None:
        i, j, (x, y) = crossing
        lat_x, lon_x = frame.to_wgs84(x, y)
        raise RouteError(
            path,
            f"the route crosses itself near lat {float(lat_x):.6f}, lon {float(lon_x):.6f} (segments {i} and {j}); "
            "split it into two routes at the crossing",
        )
    return Route(path.name, lat_a[keep], lon_a[keep], off_a[keep])


def _first_crossing(xy: np.ndarray) -> tuple[int, int, tuple[float, float]] | None:
    """The first pair of non-adjacent segments that meet (a closed loop's last and first segments may touch)."""
    line = shapely.LineString(xy)
    if line.is_simple:
        return None
    segs = [shapely.LineString(xy[k : k + 2]) for k in range(len(xy) - 1)]
    tree = shapely.STRtree(segs)
    closed = bool(np.allclose(xy[0], xy[-1]))
    for i, seg in enumerate(segs):
        for j in sorted(int(j) for j in tree.query(seg, predicate="intersects")):
            if j <= i + 1 or (closed and i == 0 and j == len(segs) - 1):
                continue
            p = seg.intersection(segs[j]).representative_point()
            return i, j, (p.x, p.y)
    # overlapping adjacent segments (the route turns back on itself)
    return 0, 1, (float(xy[1, 0]), float(xy[1, 1]))


def _gpx(path: Path, text: str) -> tuple[list[float], list[float], None]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RouteError(path, f"malformed GPX ({exc})") from None
    pts = [e for e in root.iter() if e.tag.rsplit("}", 1)[-1] == "trkpt"]
    if not pts:
        pts = [e for e in root.iter() if e.tag.rsplit("}", 1)[-1] == "rtept"]
    lat, lon = [], []
    for i, e in enumerate(pts):
        try:
            lat.append(float(e.attrib["lat"]))
            lon.append(float(e.attrib["lon"]))
        except (KeyError, ValueError):
            raise RouteError(path, f"GPX point {i} needs numeric lat and lon attributes") from None
    return lat, lon, None


def _geojson(path: Path, text: str) -> tuple[list[float], list[float], None]:
    try:
        obj = json.loads(text)
    except ValueError as exc:
        raise RouteError(path, f"malformed GeoJSON ({exc})") from None
    if isinstance(obj, dict) and obj.get("type") == "FeatureCollection":
        lines = [f for f in obj.get("features") or [] if (f.get("geometry") or {}).get("type") == "LineString"]
        if len(lines) != 1:
            raise RouteError(
                path, f"the FeatureCollection holds {len(lines)} LineString features; give exactly one (the route)"
            )
        obj = lines[0]
    if isinstance(obj, dict) and obj.get("type") == "Feature":
        obj = obj.get("geometry") or {}
    if not isinstance(obj, dict) or obj.get("type") != "LineString":
        kind = obj.get("type") if isinstance(obj, dict) else type(obj).__name__
        raise RouteError(path, f"GeoJSON {kind!r} is not a LineString; give the route as one LineString")
    lat, lon = [], []
    for i, c in enumerate(obj.get("coordinates") or []):
        try:
            lon.append(float(c[0]))
            lat.append(float(c[1]))
        except (TypeError, ValueError, IndexError):
            raise RouteError(path, f"GeoJSON coordinate {i} must be [lon, lat], got {c!r}") from None
    return lat, lon, None


def _csv(path: Path, text: str) -> tuple[list[float], list[float], list[float] | None]:
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    if not rows:
        return [], [], None
    head = [c.strip().lower() for c in rows[0]]
    lat_col = next((head.index(n) for n in LAT_NAMES if n in head), None)
    lon_col = next((head.index(n) for n in LON_NAMES if n in head), None)
    off_col = head.index(OFFSET_NAME) if OFFSET_NAME in head else None
    if lat_col is None or lon_col is None:
        if _is_number(head[0]):  # no header: lat, lon
            lat_col, lon_col, body, first = 0, 1, rows, 1
        else:
            raise RouteError(path, f"CSV header {rows[0]} names no lat and lon columns (e.g. lat,lon)")
    else:
        body, first = rows[1:], 2
    lat, lon, off = [], [], []
    for k, r in enumerate(body):
        try:
            lat.append(float(r[lat_col]))
            lon.append(float(r[lon_col]))
            off.append(float(r[off_col]) if off_col is not None else 0.0)
        except (ValueError, IndexError):
            raise RouteError(path, f"CSV line {k + first}: {','.join(r)!r} is not lat,lon numbers") from None
    return lat, lon, off if off_col is not None else None


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True
