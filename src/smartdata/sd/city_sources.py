"""Which OSM file serves which city: one file for all, a folder of files, or a per-city table.

* a file: every city reads it;
* a folder: each city reads the OSM file whose declared bounding box (file header) holds most of that
  city's frame positions; a file without a header box serves the cities whose code is in its name
  (``ATX.osm.pbf``, ``pit-roads.osm.pbf``);
* a table (``[sd.sources] ATX = "texas-latest.osm.pbf"``): the file named for the city; a file may serve
  several cities.

A city without a file gets a reason instead, and its frames are skipped with that reason.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import osmium

from ..errors import InputFileError
from .osm_file import is_osm_file


@dataclass(frozen=True)
class CitySource:
    city: str
    path: str | None  # None when no file serves the city
    reason: str = ""  # why no file serves it


def header_box_lonlat(path: str | Path) -> tuple[float, float, float, float] | None:
    """The (west, south, east, north) box an OSM file's header declares, or None."""
    try:
        reader = osmium.io.Reader(str(path), osmium.osm.osm_entity_bits.NOTHING)
        box = reader.header().box()
        reader.close()
    except RuntimeError as exc:
        raise InputFileError(path, f"not a readable OSM file ({exc})") from None
    if not box.valid():
        return None
    return (box.bottom_left.lon, box.bottom_left.lat, box.top_right.lon, box.top_right.lat)


def _in_box(box: tuple[float, float, float, float], lat: np.ndarray, lon: np.ndarray) -> int:
    w, s, e, n = box
    return int(np.count_nonzero((lon >= w) & (lon <= e) & (lat >= s) & (lat <= n)))


def resolve_city_sources(
    source: str,
    table: dict[str, str],
    points_by_city: dict[str, tuple[np.ndarray, np.ndarray]],
    pipeline: str = "the pipeline",
) -> dict[str, CitySource]:
    """The file serving each city of ``points_by_city`` (city → (lat_deg, lon_deg) of its frames)."""
    cities = sorted(points_by_city)
    if table:
        out = {}
        for c in cities:
            if c in table:
                if not Path(table[c]).is_file():
                    raise InputFileError(
                        table[c], f"OSM file of city {c} not found; fix [sd.sources] {c} in {pipeline}"
                    )
                out[c] = CitySource(c, table[c])
            else:
                out[c] = CitySource(
                    c, None, f'no SD source for city {c}: add {c} = "<OSM file>" under [sd.sources] in {pipeline}'
                )
        return out
    p = Path(source)
    if p.is_file():
        return {c: CitySource(c, str(p)) for c in cities}
    if not p.is_dir():
        raise InputFileError(
            p, f"SD source not found: give an OSM file, a folder of OSM files or an [sd.sources] table in {pipeline}"
        )
    files = sorted(f for f in p.iterdir() if f.is_file() and is_osm_file(f) and not f.name.startswith("."))
    if not files:
        raise InputFileError(p, f"no OSM files (*.osm.pbf, *.osm, ...) in this folder ([sd] source in {pipeline})")
    boxes = {f: header_box_lonlat(f) for f in files}
    out = {}
    for c in cities:
        lat, lon = points_by_city[c]
        scored = [(_in_box(b, lat, lon), -f.stat().st_size, f) for f, b in boxes.items() if b is not None]
        scored = [s for s in scored if s[0] > 0]
        if scored:
            out[c] = CitySource(c, str(max(scored)[2]))
            continue
        named = [
            f for f, b in boxes.items() if b is None and re.search(rf"(^|[^a-z]){c.lower()}([^a-z]|$)", f.name.lower())
        ]
        if named:
            out[c] = CitySource(c, str(named[0]))
        else:
            out[c] = CitySource(
                c, None, f"no OSM file in {p} covers city {c} (by header bounding box, or {c} in the file name)"
            )
    return out
