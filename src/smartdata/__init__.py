"""smartdata: everything up to and including the Parquet shards.

Readers for Argoverse 2, geo-referencing, OSM SD maps, satellite tiles, raster crops, shards and splits.
Frames and units follow ``DESIGN.md``: city frame (metres, UTM grid axes), WGS84 degrees, ENU headings
in radians counter-clockwise from true east, and the ego frame (x forward, y left, z up).
"""

__version__ = "0.1.0"
