"""Schema v1 of the Parquet shards. Core columns never change name; extra columns may be added.

| column | type |
| --- | --- |
| frame_id, scenario_id, city | string |
| timestamp_ns | int64 |
| lat_deg, lon_deg, heading_enu_rad, city_x_m, city_y_m, city_heading_rad | float64 |
| sat_jpeg, sat_source | binary (JPEG of the BEV raster, RGB), string |
| sd_points, sd_highway, sd_lanes, sd_oneway | list<list<fixed_size_list<float32, 2>>>, list<string>, list<int16>,
  list<bool> |
| lane_points, lane_type, lane_is_intersection, lane_succ | list<list<fixed_size_list<float32, 3>>>, list<string>,
  list<bool>, list<list<int32>> |

Extra columns: timestep (int16, −1 for sensor logs), sat_res_m_per_px (float32), sd_way_id (list<int64>),
sd_road_class (list<string>), simulated (bool: imagery or SD roads made by the project, not real),
map_source (string: where the lanes came from, ``av2:sha256:<hex>`` or ``<lanelet2|opendrive|apollo>:sha256:<hex>``
of the map file), sd_source (string: the SD source's label, or its file name), sat_offset_east_m /
sat_offset_north_m (float64: the imagery offset the build cut the crop with, ``[imagery] register`` / ``offsets_m``;
0 when none; shards of earlier versions lack them and read as 0).
"""

from __future__ import annotations

import pyarrow as pa

SCHEMA_VERSION = 1

PT2 = pa.list_(pa.float32(), 2)
PT3 = pa.list_(pa.float32(), 3)

CORE_FIELDS: list[pa.Field] = [
    pa.field("frame_id", pa.string(), nullable=False),
    pa.field("scenario_id", pa.string()),
    pa.field("city", pa.string()),
    pa.field("timestamp_ns", pa.int64()),
    pa.field("lat_deg", pa.float64()),
    pa.field("lon_deg", pa.float64()),
    pa.field("heading_enu_rad", pa.float64()),
    pa.field("city_x_m", pa.float64()),
    pa.field("city_y_m", pa.float64()),
    pa.field("city_heading_rad", pa.float64()),
    pa.field("sat_jpeg", pa.binary()),
    pa.field("sat_source", pa.string()),
    pa.field("sd_points", pa.list_(pa.list_(PT2))),
    pa.field("sd_highway", pa.list_(pa.string())),
    pa.field("sd_lanes", pa.list_(pa.int16())),
    pa.field("sd_oneway", pa.list_(pa.bool_())),
    pa.field("lane_points", pa.list_(pa.list_(PT3))),
    pa.field("lane_type", pa.list_(pa.string())),
    pa.field("lane_is_intersection", pa.list_(pa.bool_())),
    pa.field("lane_succ", pa.list_(pa.list_(pa.int32()))),
]
EXTRA_FIELDS: list[pa.Field] = [
    pa.field("timestep", pa.int16()),
    pa.field("sat_res_m_per_px", pa.float32()),
    pa.field("sd_way_id", pa.list_(pa.int64())),
    pa.field("sd_road_class", pa.list_(pa.string())),
    pa.field("simulated", pa.bool_()),
    pa.field("map_source", pa.string()),
    pa.field("sd_source", pa.string()),
    pa.field("sat_offset_east_m", pa.float64()),
    pa.field("sat_offset_north_m", pa.float64()),
]
SCHEMA = pa.schema(CORE_FIELDS + EXTRA_FIELDS, metadata={"smart.schema_version": str(SCHEMA_VERSION)})
CORE_COLUMNS = [f.name for f in CORE_FIELDS]
