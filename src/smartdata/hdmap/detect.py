"""Open any supported HD map by its content: Lanelet2 (OSM XML), OpenDRIVE (XML), Apollo (protobuf) or a
lane-graph GeoJSON.

- XML whose root element is ``<osm>`` → Lanelet2 (the reader then requires lanelet relations);
  ``<OpenDRIVE>`` → OpenDRIVE. Any other XML root is an error.
- JSON (the bytes start with ``{``) naming a ``"FeatureCollection"`` → lane-graph GeoJSON (``lane_geojson.py``;
  the reader then requires directed LineString lanes with ids and successors). Other JSON is an error.
- Anything else is tried as an Apollo ``Map`` message: it must parse and carry a header and lanes.
- Everything else is one :class:`HDMapError` naming the file and what it is not.

:func:`try_read_hd_map` is the build's entry point: it never raises, it returns ``(map, None)`` or
``(None, reason)`` so that a dataset build can skip a bad map and go on.
"""

from __future__ import annotations

import re
from pathlib import Path

from google.protobuf.message import DecodeError

from ..errors import SmartDataError
from .apollo import looks_like_apollo_map, parse_apollo_map, read_apollo
from .errors import HDMapError
from .lane_geojson import read_lane_geojson
from .lane_map import LaneMap
from .lanelet2 import read_lanelet2
from .opendrive import read_opendrive

FORMATS = ("lanelet2", "opendrive", "apollo", "geojson")
_XML_ROOT = re.compile(rb"<(?![?!])([A-Za-z_][\w.:-]*)")
_HEAD_BYTES = 65536
_GEOJSON_COLLECTION = re.compile(rb'"type"\s*:\s*"FeatureCollection"')


def xml_root_tag(data: bytes) -> str | None:
    """The root element's name when the bytes start like XML (after a BOM, declaration, comments), else None."""
    head = data[:_HEAD_BYTES].lstrip(b"\xef\xbb\xbf").lstrip()
    if not head.startswith(b"<"):
        return None
    head = re.sub(rb"<!--.*?-->", b"", head, flags=re.S)
    m = _XML_ROOT.search(head)
    return m.group(1).decode("ascii", errors="replace") if m else ""


def detect_format(path: str | Path, data: bytes) -> str:
    """ "lanelet2", "opendrive", "apollo" or "geojson" from the file's bytes (HDMapError for anything else)."""
    if not data:
        raise HDMapError(path, "the map file is empty")
    head = data[:_HEAD_BYTES].lstrip(b"\xef\xbb\xbf").lstrip()
    if head.startswith(b"{"):
        if _GEOJSON_COLLECTION.search(head):
            return "geojson"
        raise HDMapError(path, "a JSON file that is not a GeoJSON FeatureCollection of lanes (lane-graph GeoJSON)")
    root = xml_root_tag(data)
    if root == "osm":
        return "lanelet2"
    if root == "OpenDRIVE":
        return "opendrive"
    if root is not None:
        raise HDMapError(
            path, f"an XML file whose root is <{root or '?'}>: neither Lanelet2 (<osm>) nor OpenDRIVE (<OpenDRIVE>)"
        )
    try:
        if looks_like_apollo_map(parse_apollo_map(data)):
            return "apollo"
    except (DecodeError, RuntimeError, ValueError):
        pass
    raise HDMapError(
        path,
        "not an HD map: neither Lanelet2 / OpenDRIVE XML, an Apollo protobuf Map with a header and lanes, nor a "
        "lane-graph GeoJSON",
    )


def read_hd_map(path: str | Path) -> LaneMap:
    """The map at ``path`` in the AV2 lane-segment representation, with its georeference."""
    p = Path(path)
    if not p.is_file():
        raise HDMapError(p, "map file not found")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise HDMapError(p, f"cannot read the map ({exc.strerror})") from None
    fmt = detect_format(p, data)
    reader = {
        "lanelet2": read_lanelet2,
        "opendrive": read_opendrive,
        "apollo": read_apollo,
        "geojson": read_lane_geojson,
    }[fmt]
    return reader(p, data)


def try_read_hd_map(path: str | Path) -> tuple[LaneMap | None, str | None]:
    """``(map, None)``, or ``(None, reason)`` naming the file and the problem; never raises."""
    try:
        return read_hd_map(path), None
    except SmartDataError as exc:
        return None, str(exc)
    except Exception as exc:  # a reader bug must not stop a build: report it as this map's problem
        return None, f"{path}: unexpected {type(exc).__name__} while reading the map ({exc})"
