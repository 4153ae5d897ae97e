"""Road records from a local OSM file (``.osm``, ``.osm.pbf``, ``.osm.xml.gz``, ``.osm.bz2``) with pyosmium 4.x.

One streaming pass with a node-location table; only ways with a ``highway`` tag reach Python. A way with
any node whose location is missing (a clipped extract) is reported in ``RoadSet.skipped`` and never
silently truncated. The header's bounding box, when the file declares one, is the extract's coverage.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import cast

import numpy as np
import osmium

from ..errors import InputFileError
from .road import RoadRecord, RoadSet, SkippedWay

OSM_SUFFIXES = (".osm", ".osm.pbf", ".pbf", ".osm.xml", ".osm.xml.gz", ".osm.gz", ".osm.bz2", ".xml", ".xml.gz")


def is_osm_file(path: str | Path) -> bool:
    name = Path(path).name.lower()
    return any(name.endswith(s) for s in OSM_SUFFIXES)


def read_osm_file(path: str | Path, highway_values: frozenset[str] | None = None) -> RoadSet:
    """Every ``highway`` way of the file (restricted to ``highway_values`` when given)."""
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "OSM file not found")
    if p.stat().st_size == 0:
        raise InputFileError(p, "OSM file is empty")
    records: list[RoadRecord] = []
    skipped: list[SkippedWay] = []
    try:
        reader = osmium.io.Reader(str(p), osmium.osm.osm_entity_bits.NOTHING)
        box = reader.header().box()
        reader.close()
        bounds = (
            (box.bottom_left.lon, box.bottom_left.lat, box.top_right.lon, box.top_right.lat) if box.valid() else None
        )
        fp = (
            osmium.FileProcessor(str(p), osmium.osm.NODE | osmium.osm.WAY)
            .with_locations()
            .with_filter(osmium.filter.EntityFilter(osmium.osm.WAY))
            .with_filter(osmium.filter.KeyFilter("highway"))
        )
        for way in cast(Iterator[osmium.osm.Way], fp):  # the entity filter passes ways only
            tags = {t.k: t.v for t in way.tags}
            if highway_values is not None and tags.get("highway") not in highway_values:
                continue
            coords = []
            missing = 0
            for n in way.nodes:
                loc = n.location
                if loc.valid():
                    coords.append((loc.lon, loc.lat))
                else:
                    missing += 1
            if missing:
                skipped.append(SkippedWay(way.id, f"{missing} of {len(way.nodes)} node locations missing"))
                continue
            if len(coords) < 2:
                skipped.append(SkippedWay(way.id, f"only {len(coords)} node(s)"))
                continue
            records.append(RoadRecord(int(way.id), np.array(coords, dtype=np.float64), tags))
    except RuntimeError as exc:
        raise InputFileError(p, f"corrupt or truncated OSM file ({exc})") from None
    return RoadSet(records, skipped, str(p), bounds)
