"""Clipping a large OSM file (a state extract) to a city's footprint cells, streaming with pyosmium.

Three streaming passes over the input, none of which holds the input in memory:

1. nodes only (ways are skipped inside libosmium): the ids of the nodes that lie in the cells;
2. ways with a ``highway`` tag in the filter (filtered inside libosmium by key): a way is kept when one
   of its nodes was found in pass 1; the ids of all its nodes are recorded;
3. the kept ways and all their nodes are written to the output (a complete-ways extract, so every kept way
   has every node location, like ``osmium extract --strategy complete_ways``).

Memory is bounded by the clipped output: Python sets of the node ids inside the cells and of the kept ways'
nodes and ids (about 70 bytes per id), never by the input's size. The output header carries the input's
bounding box, so a frame's coverage is still judged against the area the source file covers.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import osmium

from ..atomic import default_file_mode, raise_if_disk_full, temp_tag
from ..errors import InputFileError
from .footprint_cells import _LON_SPAN, CELL_DEG, FootprintCells

CLIP_VERSION = 1  # bump when the clip's output for the same inputs changes


@dataclass(frozen=True)
class ClipReport:
    source: str
    out: str
    nodes_in_cells: int
    ways_kept: int
    nodes_written: int
    seconds: float


def _header_box(path: Path) -> osmium.osm.Box | None:
    reader = osmium.io.Reader(str(path), osmium.osm.osm_entity_bits.NOTHING)
    try:
        box = reader.header().box()
    finally:
        reader.close()
    return box if box.valid() else None


def clip_osm_file(
    src: str | Path, cells: FootprintCells, highway_values: frozenset[str] | None, out: str | Path
) -> ClipReport:
    """Write the highway ways of ``src`` that touch ``cells`` (with all their nodes) to ``out`` (.osm.pbf)."""
    src, out = Path(src), Path(out)
    if not src.is_file():
        raise InputFileError(src, "OSM file not found; fix [sd] source / [sd.sources] in the pipeline")
    t0 = time.perf_counter()
    codes = cells.codes
    floor = math.floor
    inside: set[int] = set()
    tmp: Path | None = None
    try:
        box = _header_box(src)
        for n in _nodes(src):  # pass 1
            loc = n.location
            if loc.valid() and floor(loc.lat / CELL_DEG) * _LON_SPAN + floor(loc.lon / CELL_DEG) % _LON_SPAN in codes:
                inside.add(n.id)
        keep_ways: set[int] = set()
        needed: set[int] = set()
        for w in _highways(src):  # pass 2
            if highway_values is not None and w.tags.get("highway") not in highway_values:
                continue
            refs = [nr.ref for nr in w.nodes]
            if any(r in inside for r in refs):
                keep_ways.add(w.id)
                needed.update(refs)
        n_inside = len(inside)
        del inside
        header = osmium.io.Header()
        if box is not None:
            header.add_box(box)
        header.set("generator", f"smart sd clip v{CLIP_VERSION}")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".tmp-{out.name}.{temp_tag()}.{os.urandom(4).hex()}.osm.pbf")  # unique per writer
        written = 0
        writer = osmium.SimpleWriter(str(tmp), header=header)
        try:  # pass 3: nodes first, then ways (the order readers with a location table need)
            for n in _nodes(src):
                if n.id in needed:
                    writer.add_node(n)
                    written += 1
            for w in _highways(src):
                if w.id in keep_ways:
                    writer.add_way(w)
            writer.close()
        except BaseException:
            _close_quietly(writer)
            raise
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, out)  # concurrent clippers of the same key write the same bytes: the last rename wins
    except BaseException as exc:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise_if_disk_full(exc, out)
        if isinstance(exc, RuntimeError):
            raise InputFileError(src, f"corrupt or truncated OSM file ({exc})") from None
        raise
    return ClipReport(str(src), str(out), n_inside, len(keep_ways), written, time.perf_counter() - t0)


def _nodes(src: Path) -> Iterator[osmium.osm.Node]:
    """The nodes of ``src`` (a processor of nodes yields nothing else)."""
    return cast(Iterator[osmium.osm.Node], osmium.FileProcessor(str(src), osmium.osm.NODE))


def _highways(src: Path) -> Iterator[osmium.osm.Way]:
    """The ways of ``src`` with a ``highway`` tag."""
    ways = osmium.FileProcessor(str(src), osmium.osm.WAY).with_filter(osmium.filter.KeyFilter("highway"))
    return cast(Iterator[osmium.osm.Way], ways)


def _close_quietly(writer: osmium.SimpleWriter) -> None:
    """Close a writer that failed (a full disk). libosmium's writer then stays in its error state and its C++
    destructor would throw again, which aborts the process (``terminate``) instead of reporting one line; so a
    failed writer is kept alive for the rest of the process (one small object, on a path that ends the command)."""
    try:
        writer.close()
    except (RuntimeError, OSError):
        pass
    import ctypes

    ctypes.pythonapi.Py_IncRef(ctypes.py_object(writer))  # never destroyed: its destructor cannot abort us
