"""A synthetic state-size OSM extract: real roads of a sample city inside a large box of filler highways.

Used by the SD-scale benchmark and tests: the real roads (complete ways read from the sample's extracts)
keep their way ids, tags and coordinates; filler ways (``nodes_per_way`` nodes, 30–300 m apart, random
drivable ``highway`` values, seeded) are spread uniformly over a ``span_km`` box centred on the real roads,
outside a keep-out zone of ``keep_out_m`` around them, so the real city's crops are the same whatever the
number of filler ways. Node ids: real nodes from 1, filler nodes after; filler way ids from 10¹⁰ (above any
real OSM way id). The header declares the whole box.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import osmium

from .road import RoadRecord

FILLER_WAY_ID0 = 10_000_000_000
_FILLER_HIGHWAYS = (
    "residential",
    "residential",
    "residential",
    "service",
    "tertiary",
    "secondary",
    "primary",
    "unclassified",
    "track",
)


def write_synthetic_state(
    out: str | Path,
    real_roads: list[RoadRecord],
    n_filler_ways: int,
    span_km: float = 500.0,
    nodes_per_way: int = 3,
    keep_out_m: float = 3000.0,
    seed: int = 0,
) -> dict:
    """Write the extract atomically (temporary file, then rename); returns its counts and box."""
    out = Path(out)
    allpts = np.concatenate([r.lonlat_deg for r in real_roads])
    lon_c, lat_c = float(allpts[:, 0].mean()), float(allpts[:, 1].mean())
    half_lat = span_km * 500.0 / 111_000.0
    half_lon = half_lat / math.cos(math.radians(lat_c))
    box = (lon_c - half_lon, lat_c - half_lat, lon_c + half_lon, lat_c + half_lat)
    ko_lat = keep_out_m / 111_000.0
    ko_lon = ko_lat / math.cos(math.radians(lat_c))
    ko = (
        allpts[:, 0].min() - ko_lon,
        allpts[:, 1].min() - ko_lat,
        allpts[:, 0].max() + ko_lon,
        allpts[:, 1].max() + ko_lat,
    )
    rng = np.random.default_rng(seed)
    header = osmium.io.Header()
    header.add_box(osmium.osm.Box(osmium.osm.Location(box[0], box[1]), osmium.osm.Location(box[2], box[3])))
    header.set("generator", "smart synthetic state extract")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".tmp-{os.getpid()}-{out.name}")
    tmp.unlink(missing_ok=True)
    writer = osmium.SimpleWriter(str(tmp), header=header)
    node_id = 0
    real_refs = []
    try:
        for r in real_roads:
            refs = []
            for lon, lat in r.lonlat_deg:
                node_id += 1
                writer.add_node(osmium.osm.mutable.Node(id=node_id, location=(float(lon), float(lat))))
                refs.append(node_id)
            real_refs.append(refs)
        filler_node0 = node_id + 1
        chunk = 100_000
        for start in range(0, n_filler_ways, chunk):  # filler nodes: way k owns nodes filler_node0 + k·n + i
            k = min(chunk, n_filler_ways - start)
            lon0 = rng.uniform(box[0], box[2], k)
            lat0 = rng.uniform(box[1], box[3], k)
            inside_ko = (lon0 > ko[0]) & (lon0 < ko[2]) & (lat0 > ko[1]) & (lat0 < ko[3])
            lat0 = np.where(inside_ko, np.where(lat0 > lat_c, ko[3], ko[1]) + np.sign(lat0 - lat_c) * 0.01, lat0)
            steps = rng.uniform(30.0, 300.0, (k, nodes_per_way - 1))
            ang = rng.uniform(0, 2 * math.pi, (k, 1))
            dlat = np.cumsum(steps * np.sin(ang) / 111_000.0, axis=1)
            dlon = np.cumsum(steps * np.cos(ang) / (111_000.0 * math.cos(math.radians(lat_c))), axis=1)
            lats = np.concatenate([lat0[:, None], lat0[:, None] + dlat], axis=1)
            lons = np.concatenate([lon0[:, None], lon0[:, None] + dlon], axis=1)
            nid = filler_node0 + start * nodes_per_way
            for la, lo in zip(lats.ravel().tolist(), lons.ravel().tolist()):
                writer.add_node(osmium.osm.mutable.Node(id=nid, location=(lo, la)))
                nid += 1
        for r, refs in zip(
            sorted(real_roads, key=lambda r: r.way_id),
            [real_refs[i] for i in np.argsort([r.way_id for r in real_roads])],
        ):
            writer.add_way(osmium.osm.mutable.Way(id=r.way_id, nodes=refs, tags=r.tags))
        hw = rng.integers(0, len(_FILLER_HIGHWAYS), n_filler_ways)
        for k in range(n_filler_ways):
            n0 = filler_node0 + k * nodes_per_way
            writer.add_way(
                osmium.osm.mutable.Way(
                    id=FILLER_WAY_ID0 + k,
                    nodes=list(range(n0, n0 + nodes_per_way)),
                    tags={"highway": _FILLER_HIGHWAYS[hw[k]]},
                )
            )
    finally:
        writer.close()
    os.replace(tmp, out)
    return {
        "real_ways": len(real_roads),
        "filler_ways": n_filler_ways,
        "nodes": node_id + n_filler_ways * nodes_per_way,
        "box_lonlat": box,
        "span_km": span_km,
        "bytes": out.stat().st_size,
    }
