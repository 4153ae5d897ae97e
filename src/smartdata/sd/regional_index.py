"""A regional SD index: roads projected once into a local metric frame, an STRtree, fast per-frame crops.

Local frame: a transverse Mercator projection centred on the region (scale error < 2·10⁻⁵ within 30 km
of the centre, i.e. < 1 mm across a crop). Per frame: the ego position is projected, the ego heading is
turned from ENU into the local grid (adding the local grid convergence), the rotated region box queries
the tree, and the hits are transformed into the ego frame and clipped to the region (plus a margin).
A road that leaves and re-enters the box gives two polylines with the same way id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from pyproj import CRS, Proj, Transformer

from ..geometry.polyline import clip_to_region
from ..geometry.region import DEFAULT_REGION, EgoRegion
from .attributes import DRIVABLE_HIGHWAYS, RoadAttributes, directed_polyline
from .crop import SDCrop, SDPolyline
from .road import RoadRecord, RoadSet


@dataclass(frozen=True)
class _Road:
    way_id: int
    xy_m: np.ndarray  # [N, 2] local metric frame
    attributes: RoadAttributes


class RegionalSDIndex:
    """Build once per region (seconds for a city), query per frame (sub-millisecond)."""

    def __init__(
        self,
        roads: RoadSet | list[RoadRecord],
        highway_values: frozenset[str] | None = DRIVABLE_HIGHWAYS,
        center_lonlat: tuple[float, float] | None = None,
    ) -> None:
        records = roads.records if isinstance(roads, RoadSet) else list(roads)
        if highway_values is not None:
            records = [r for r in records if r.tags.get("highway") in highway_values]
        self.source = roads.source if isinstance(roads, RoadSet) else "records"
        if center_lonlat is None:
            if records:
                allpts = np.concatenate([r.lonlat_deg for r in records])
                center_lonlat = (float(allpts[:, 0].mean()), float(allpts[:, 1].mean()))
            else:
                center_lonlat = (0.0, 0.0)
        self.center_lonlat = center_lonlat
        crs = CRS.from_dict(
            {
                "proj": "tmerc",
                "lat_0": center_lonlat[1],
                "lon_0": center_lonlat[0],
                "k": 1,
                "x_0": 0,
                "y_0": 0,
                "ellps": "WGS84",
                "units": "m",
            }
        )
        self._to_local = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self._proj = Proj(crs)
        self.roads: list[_Road] = []
        if records:
            lines = [directed_polyline(r) for r in records]
            sizes = [len(l) for l in lines]
            x, y = self._to_local.transform(
                np.concatenate([l[:, 0] for l in lines]), np.concatenate([l[:, 1] for l in lines])
            )
            xy = np.stack([x, y], axis=1)
            offsets = np.concatenate([[0], np.cumsum(sizes)])
            for r, a, b in zip(records, offsets[:-1], offsets[1:]):
                self.roads.append(_Road(r.way_id, xy[a:b], RoadAttributes.from_tags(r.tags)))
        self._tree = shapely.STRtree([shapely.LineString(r.xy_m) for r in self.roads])
        self.extent_lonlat: tuple[float, float, float, float] | None  # WGS84 (lon0, lat0, lon1, lat1)
        if isinstance(roads, RoadSet) and roads.bounds_lonlat is not None:
            self.extent_lonlat = roads.bounds_lonlat
        elif records:
            ext = np.concatenate([r.lonlat_deg for r in (roads.records if isinstance(roads, RoadSet) else records)])
            self.extent_lonlat = (
                float(ext[:, 0].min()),
                float(ext[:, 1].min()),
                float(ext[:, 0].max()),
                float(ext[:, 1].max()),
            )
        else:
            self.extent_lonlat = None

    def covers(self, lat_deg: float, lon_deg: float, radius_m: float = 56.0) -> bool:
        """Whether a disc around the point lies inside the extract: its declared box, else the extent of its roads."""
        if self.extent_lonlat is None:
            return False
        dlat = radius_m / 111_000.0
        dlon = radius_m / (111_000.0 * max(math.cos(math.radians(lat_deg)), 0.05))
        lo0, la0, lo1, la1 = self.extent_lonlat
        return lo0 <= lon_deg - dlon and lon_deg + dlon <= lo1 and la0 <= lat_deg - dlat and lat_deg + dlat <= la1

    def __len__(self) -> int:
        return len(self.roads)

    def ego_pose_local(self, lat_deg: float, lon_deg: float, heading_enu_rad: float) -> tuple[float, float, float]:
        """(x_m, y_m, heading_rad) of the ego in the local grid frame."""
        x, y = self._to_local.transform(lon_deg, lat_deg)
        gamma = math.radians(float(self._proj.get_factors(lon_deg, lat_deg).meridian_convergence))
        return float(x), float(y), heading_enu_rad + gamma

    def crop(
        self,
        lat_deg: float,
        lon_deg: float,
        heading_enu_rad: float,
        frame_id: str = "",
        region: EgoRegion = DEFAULT_REGION,
        margin_m: float = 0.0,
    ) -> SDCrop:
        x0, y0, th = self.ego_pose_local(lat_deg, lon_deg, heading_enu_rad)
        box = region.expanded(margin_m) if margin_m else region
        c, s = math.cos(th), math.sin(th)
        corners = np.array(box.corners_xy())
        world = corners @ np.array([[c, s], [-s, c]]) + [x0, y0]
        hits = self._tree.query(shapely.Polygon(world), predicate="intersects")
        out: list[SDPolyline] = []
        rot = np.array([[c, -s], [s, c]])  # ego = (p - p0) @ rot
        for i in sorted(hits, key=lambda k: self.roads[k].way_id):
            road = self.roads[i]
            ego = (road.xy_m - [x0, y0]) @ rot
            for piece in clip_to_region(ego, box):
                out.append(SDPolyline(road.way_id, piece.astype(np.float32), road.attributes))
        return SDCrop(frame_id, out)
