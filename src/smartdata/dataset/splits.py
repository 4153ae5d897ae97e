"""Geo-disjoint splits: no val/test footprint touches a train footprint.

1. Every frame has a footprint: its 100 m × 50 m region, rotated by the city heading, in the city frame.
2. Frames fall into square cells of ``cell_m`` per city; per city, the cells are ranked by a hash of
   (seed, city, cell) and the first ``val`` (then ``test``) fraction of cells go to val (test), the rest
   to train. The hash makes the assignment independent of file order, and passing several datasets at
   once (first-stage shards and an OpenLane-V2-style frame list) gives them consistent splits.
3. A val or test frame whose footprint, grown by ``buffer_m``, intersects a train footprint (or a test
   frame touching a val footprint) straddles a cell border: it is dropped and counted.
The leakage report states the minimum train–val footprint distance and the overlapping pairs (0).

HD-map frames (city ``HDMAP``) carry each map's own local frame in ``city_*``, which differs from map to map, so
their footprints are placed from ``lat_deg`` / ``lon_deg`` / ``heading_enu_rad`` in the UTM zone of their
longitude (city key ``HDMAP:UTM<zone><N|S>``): two maps of one place share cells and their footprints are
compared, maps far apart never are.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from pyproj import Geod, Transformer

from ..errors import ConfigError, InputFileError
from ..geometry.region import DEFAULT_REGION
from ..hdmap.drive_frames import HDMAP_CITY
from ..storage.location import as_location

_GEOD = Geod(ellps="WGS84")
_HEADING_STEP_M = 10.0


@dataclass(frozen=True)
class FrameFootprint:
    frame_id: str
    city: str
    x_m: float
    y_m: float
    heading_rad: float
    dataset: str = ""

    def polygon(self) -> shapely.Polygon:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        pts = [(self.x_m + c * x - s * y, self.y_m + s * x + c * y) for x, y in DEFAULT_REGION.corners_xy()]
        return shapely.Polygon(pts)


@dataclass
class SplitResult:
    splits: dict[str, list[str]]
    dropped: dict[str, int]
    min_train_val_distance_m: float | None
    min_train_test_distance_m: float | None
    overlapping_pairs: int
    cells: dict[str, int] = field(default_factory=dict)

    def report(self) -> dict:
        return {
            "frames": {k: len(v) for k, v in self.splits.items()},
            "dropped_straddling": self.dropped,
            "min_train_val_footprint_distance_m": self.min_train_val_distance_m,
            "min_train_test_footprint_distance_m": self.min_train_test_distance_m,
            "overlapping_train_eval_pairs": self.overlapping_pairs,
            "cells": self.cells,
        }


def _rank(seed: int, city: str, cell: tuple[int, int]) -> str:
    return hashlib.sha256(f"{seed}:{city}:{cell[0]}:{cell[1]}".encode()).hexdigest()


def _min_distance(a: list[shapely.Polygon], b: list[shapely.Polygon]) -> float | None:
    if not a or not b:
        return None
    tree = shapely.STRtree(b)
    idx = tree.query_nearest(a, return_distance=True, all_matches=False)
    return float(np.min(idx[1]))


def geo_disjoint_split(
    frames: list[FrameFootprint],
    cell_m: float = 200.0,
    val: float = 0.15,
    test: float = 0.0,
    seed: int = 0,
    buffer_m: float = 0.0,
) -> SplitResult:
    if not (0 <= val and 0 <= test and val + test < 1):
        raise ConfigError(f"--val {val} and --test {test} must be fractions with val + test < 1")
    if cell_m <= 0:
        raise ConfigError(f"--cell-m must be > 0, got {cell_m}")
    cell_of = {f.frame_id: (f.city, (int(math.floor(f.x_m / cell_m)), int(math.floor(f.y_m / cell_m)))) for f in frames}
    split_of_cell: dict[tuple, str] = {}
    for city in sorted({f.city for f in frames}):
        cells = sorted({c for k, (ci, c) in cell_of.items() if ci == city}, key=lambda c: _rank(seed, city, c))
        n_val = int(round(val * len(cells)))
        n_test = int(round(test * len(cells)))
        if val > 0 and n_val == 0 and len(cells) > 1:
            n_val = 1
        if test > 0 and n_test == 0 and len(cells) - n_val > 1:
            n_test = 1
        for i, c in enumerate(cells):
            split_of_cell[(city, c)] = "val" if i < n_val else "test" if i < n_val + n_test else "train"
    assigned: dict[str, list[FrameFootprint]] = {"train": [], "val": [], "test": []}
    for f in frames:
        assigned[split_of_cell[cell_of[f.frame_id]]].append(f)
    polys = {f.frame_id: f.polygon() for f in frames}
    dropped = {"val": 0, "test": 0}

    def filter_against(cands: list[FrameFootprint], against: list[FrameFootprint], key: str) -> list[FrameFootprint]:
        if not against or not cands:
            return cands
        tree = shapely.STRtree([polys[f.frame_id] for f in against])
        keep = []
        for f in cands:
            g = polys[f.frame_id].buffer(buffer_m) if buffer_m > 0 else polys[f.frame_id]
            if len(tree.query(g, predicate="intersects")):
                dropped[key] += 1
            else:
                keep.append(f)
        return keep

    val_f = filter_against(assigned["val"], assigned["train"], "val")
    test_f = filter_against(filter_against(assigned["test"], assigned["train"], "test"), val_f, "test")
    train_p = [polys[f.frame_id] for f in assigned["train"]]
    val_p = [polys[f.frame_id] for f in val_f]
    test_p = [polys[f.frame_id] for f in test_f]
    overlaps = 0
    if train_p:
        tree = shapely.STRtree(train_p)
        overlaps = sum(len(tree.query(p, predicate="intersects")) for p in val_p + test_p)
    return SplitResult(
        {
            "train": sorted(f.frame_id for f in assigned["train"]),
            "val": sorted(f.frame_id for f in val_f),
            "test": sorted(f.frame_id for f in test_f),
        },
        dropped,
        _min_distance(val_p, train_p),
        _min_distance(test_p, train_p),
        overlaps,
        {s: sum(1 for v in split_of_cell.values() if v == s) for s in ("train", "val", "test")},
    )


def utm_footprint(
    frame_id: str, city: str, lat_deg: float, lon_deg: float, heading_enu_rad: float, dataset: str = ""
) -> FrameFootprint:
    """A footprint in the UTM zone of the longitude; the grid heading from a point ``_HEADING_STEP_M`` ahead."""
    zone = min(60, max(1, int(math.floor((lon_deg + 180.0) / 6.0)) + 1))
    north = lat_deg >= 0
    to_utm = _utm_transformer(zone, north)
    az_deg = 90.0 - math.degrees(heading_enu_rad)  # azimuth: clockwise from true north
    lon2, lat2, _ = _GEOD.fwd(lon_deg, lat_deg, az_deg, _HEADING_STEP_M)
    x, y = to_utm.transform([lon_deg, lon2], [lat_deg, lat2])
    heading = math.atan2(y[1] - y[0], x[1] - x[0])
    return FrameFootprint(
        frame_id, f"{city}:UTM{zone}{'N' if north else 'S'}", float(x[0]), float(y[0]), heading, dataset
    )


_UTM: dict[tuple[int, bool], Transformer] = {}


def _utm_transformer(zone: int, north: bool) -> Transformer:
    if (zone, north) not in _UTM:
        _UTM[(zone, north)] = Transformer.from_crs(
            "EPSG:4326", f"EPSG:{(32600 if north else 32700) + zone}", always_xy=True
        )
    return _UTM[(zone, north)]


def _footprint(d: dict, dataset: str) -> FrameFootprint:
    if d["city"] == HDMAP_CITY:
        return utm_footprint(d["frame_id"], d["city"], d["lat_deg"], d["lon_deg"], d["heading_enu_rad"], dataset)
    return FrameFootprint(d["frame_id"], d["city"], d["city_x_m"], d["city_y_m"], d["city_heading_rad"], dataset)


_COLUMNS = ["frame_id", "city", "city_x_m", "city_y_m", "city_heading_rad", "lat_deg", "lon_deg", "heading_enu_rad"]


def footprints_from_path(path: str | Path) -> list[FrameFootprint]:
    """Frames of a dataset folder (its shards; local or ``s3://`` / ``gs://``) or of a frames JSON list (``smart av2
    frames --json``)."""
    p = as_location(path)
    if p.is_dir():
        from ..shards.reader import DatasetReader

        reader = DatasetReader(p)
        return [_footprint(r, str(p)) for r in reader.iter_rows(columns=_COLUMNS)]
    if not p.is_file():
        raise InputFileError(p, "not a dataset folder nor a frames JSON file")
    try:
        data = json.loads(p.read_text())
        return [_footprint(d, str(p)) for d in data]
    except (ValueError, KeyError, TypeError) as exc:
        raise InputFileError(
            p,
            f"not a frames list with frame_id, city, city_x_m, city_y_m, city_heading_rad "
            f"(HDMAP frames: lat_deg, lon_deg, heading_enu_rad) ({exc})",
        ) from None
