"""Geo-referenced HD maps beside AV2: Lanelet2, OpenDRIVE, Apollo and lane-graph GeoJSON maps as AV2 lane-segment
maps.

Public API (for the dataset build):

- :func:`read_hd_map` (path → :class:`LaneMap`, raises :class:`HDMapError`) and :func:`try_read_hd_map`
  (path → ``(LaneMap | None, reason | None)``, never raises). ``LaneMap.hd_map`` is an AV2 ``HDMap`` in the map's
  local metric frame (``lane_graph_for_frame`` / ``build_chains`` take it unchanged); ``LaneMap.georef`` maps
  that frame ↔ WGS84; ``LaneMap.summary()`` gives lanes, lane km, successors, bounding box and CRS.
- :class:`DriveSamplingConfig` and :func:`sample_drive_frames` (map → AV2 ``Frame`` list, ids stable);
  :func:`frame_at_pose` (one frame at a WGS84 pose).
- :func:`derived_sd_roads` (map → ``RoadSet`` of degraded SD roads, labelled simulated).
- :func:`render_lane_map_imagery` (simulated tiles around given frames) and :func:`licence_note` (the LICENSE /
  NOTICE / README next to a map, for the manifest).
"""

from .derived_sd import DerivedSDConfig, derived_sd_roads
from .detect import FORMATS, detect_format, read_hd_map, try_read_hd_map
from .drive_frames import DriveSamplingConfig, frame_at_pose, sample_drive_frames
from .errors import HDMapError
from .georef import MapGeoref
from .lane_map import LaneMap, MapSummary
from .licence import LicenceNote, licence_note
from .sim_imagery import render_lane_map_imagery

__all__ = [
    "FORMATS",
    "DerivedSDConfig",
    "DriveSamplingConfig",
    "HDMapError",
    "LaneMap",
    "LicenceNote",
    "MapGeoref",
    "MapSummary",
    "derived_sd_roads",
    "detect_format",
    "frame_at_pose",
    "licence_note",
    "read_hd_map",
    "render_lane_map_imagery",
    "sample_drive_frames",
    "try_read_hd_map",
]
