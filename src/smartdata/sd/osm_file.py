"""Road records from a local OSM file (``.osm``, ``.osm.pbf``, ``.osm.xml.gz``, ``.osm.bz2``) with pyosmium 4.x.

One streaming pass with a node-location table; only ways with a ``highway`` tag reach Python. A clipped extract
often lacks the ``<node>`` elements of a way's outer nodes but carries their coordinates on the way itself
(``<nd ref=… lat=… lon=…>``, as ``osmium add-locations-to-ways`` and Overpass's ``out geom`` write them): the
location table does not know those nodes, so a second pass, without the table, reads the inline coordinates of
exactly those ways (the real sample's Miami extract: 24 of its 82 drivable ways, the ego's own street among
them). A way with a node whose location is missing both ways is reported in ``RoadSet.skipped`` and never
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
        order: list[int] = []  # way ids of the records (and of the incomplete ways) in file order
        kept: dict[int, RoadRecord] = {}
        incomplete: dict[int, int] = {}  # way id → nodes the location table lacks
        for way in cast(Iterator[osmium.osm.Way], fp):  # the entity filter passes ways only
            tags = {t.k: t.v for t in way.tags}
            if highway_values is not None and tags.get("highway") not in highway_values:
                continue
            coords, missing = _way_coords(way)
            if missing:
                incomplete[way.id] = missing
                order.append(way.id)
            elif _keep(kept, skipped, way, coords, tags):
                order.append(way.id)
        if incomplete:
            inline = osmium.FileProcessor(str(p), osmium.osm.WAY).with_filter(osmium.filter.KeyFilter("highway"))
            for way in cast(Iterator[osmium.osm.Way], inline):
                if way.id in incomplete:
                    coords, missing = _way_coords(way)
                    if missing:
                        why = f"{incomplete[way.id]} of {len(way.nodes)} node locations missing"
                        skipped.append(SkippedWay(way.id, why))
                    else:
                        _keep(kept, skipped, way, coords, {t.k: t.v for t in way.tags})
        records = [kept[i] for i in order if i in kept]
    except RuntimeError as exc:
        raise InputFileError(p, f"corrupt or truncated OSM file ({exc})") from None
    return RoadSet(records, skipped, str(p), bounds)


def _way_coords(way: osmium.osm.Way) -> tuple[list[tuple[float, float]], int]:
    """(lon, lat) of the way's nodes that have a location, and how many have none."""
    coords = [(n.location.lon, n.location.lat) for n in way.nodes if n.location.valid()]
    return coords, len(way.nodes) - len(coords)


def _keep(
    kept: dict[int, RoadRecord], skipped: list[SkippedWay], way: osmium.osm.Way, coords: list, tags: dict[str, str]
) -> bool:
    if len(coords) < 2:
        skipped.append(SkippedWay(way.id, f"only {len(coords)} node(s)"))
        return False
    kept[way.id] = RoadRecord(int(way.id), np.array(coords, dtype=np.float64), tags)
    return True
