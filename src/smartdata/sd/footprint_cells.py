"""The union of frame footprints as a set of cells on a fixed WGS84 grid (what a city's roads are clipped to).

Grid: cells of ``CELL_DEG`` = 0.001° (≈ 111 m north–south, 80–95 m east–west in the AV2 cities), indexed
``(floor(lat / CELL_DEG), floor(lon / CELL_DEG))``. A frame marks every cell of the lat/lon box around its
ego position that holds the disc of radius ``reach_m`` (a superset of the disc: the clip keeps a little
more than needed, never less). Because the grid is fixed, the same frames always give the same cells, and
a frame added inside already-covered cells leaves the set (and the cache key of the clip) unchanged.

``reach_m`` = footprint radius + margin + ``SEGMENT_REACH_M``: a way is kept when one of its nodes lies in
the cells, so the extra reach catches a road whose segment crosses a footprint with both end nodes outside
it. A segment of length L that meets a disc of radius R has an end within √(R² + (L/2)²) ≤ R + L/2 of the
centre, so segments up to 2 · SEGMENT_REACH_M = 1 km long are caught; OSM road segments are far shorter
almost everywhere (long straight motorway segments are the exception this bound names).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

CELL_DEG = 0.001
SEGMENT_REACH_M = 500.0
_M_PER_DEG_LAT = 111_000.0
_LON_SPAN = 1 << 20  # cell codes: lat_index * _LON_SPAN + (lon_index mod _LON_SPAN)


def cell_code(lat_deg: float, lon_deg: float) -> int:
    return math.floor(lat_deg / CELL_DEG) * _LON_SPAN + (math.floor(lon_deg / CELL_DEG) % _LON_SPAN)


@dataclass(frozen=True)
class FootprintCells:
    codes: frozenset[int]
    reach_m: float

    @classmethod
    def from_points(cls, lat_deg: np.ndarray, lon_deg: np.ndarray, reach_m: float) -> "FootprintCells":
        lat = np.asarray(lat_deg, dtype=np.float64)
        lon = np.asarray(lon_deg, dtype=np.float64)
        if len(lat) == 0:
            return cls(frozenset(), reach_m)
        ilat = np.floor(lat / CELL_DEG).astype(np.int64)
        ilon = np.floor(lon / CELL_DEG).astype(np.int64)
        centres, first = np.unique(ilat * _LON_SPAN + (ilon % _LON_SPAN), return_index=True)
        ilat, ilon = ilat[first], ilon[first]
        # the widest cos(lat) of any point decides the east–west cell count (conservative everywhere)
        cos_min = max(math.cos(math.radians(float(np.max(np.abs(lat))) + 0.1)), 0.05)
        klat = int(math.ceil(reach_m / (_M_PER_DEG_LAT * CELL_DEG))) + 1
        klon = int(math.ceil(reach_m / (_M_PER_DEG_LAT * cos_min * CELL_DEG))) + 1
        dlat, dlon = np.meshgrid(np.arange(-klat, klat + 1), np.arange(-klon, klon + 1), indexing="ij")
        codes: set[int] = set()
        for start in range(0, len(centres), 4096):  # bounded temporaries: 4096 cells × the offsets at a time
            la = ilat[start : start + 4096, None] + dlat.ravel()[None, :]
            lo = ilon[start : start + 4096, None] + dlon.ravel()[None, :]
            codes.update(np.unique(la * _LON_SPAN + (lo % _LON_SPAN)).tolist())
        return cls(frozenset(codes), reach_m)

    def __len__(self) -> int:
        return len(self.codes)

    def contains(self, lat_deg: float, lon_deg: float) -> bool:
        return cell_code(lat_deg, lon_deg) in self.codes

    def digest(self) -> str:
        """Content hash of the cell set (the clip cache key uses it)."""
        arr = np.array(sorted(self.codes), dtype=np.int64)
        h = hashlib.sha256(arr.tobytes())
        h.update(f"cell_deg={CELL_DEG};reach_m={self.reach_m:.3f}".encode())
        return h.hexdigest()

    def area_km2(self) -> float:
        """Approximate area covered (for reports)."""
        if not self.codes:
            return 0.0
        lat_mid = (sum(c // _LON_SPAN for c in self.codes) / len(self.codes)) * CELL_DEG
        cell_km2 = (_M_PER_DEG_LAT * CELL_DEG / 1000) ** 2 * math.cos(math.radians(lat_mid))
        return len(self.codes) * cell_km2
