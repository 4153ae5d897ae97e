"""The SD feature encoding shared by the dataset builder and the model.

Each polyline → N = 11 points evenly by arc length (ego metres), the m′ polylines nearest to the ego are
kept (padded with a validity mask), and an attribute vector α per polyline:

    α = [one-hot road class (8) | lanes / 4 (0 if unknown) | lanes known | one-way | bridge | tunnel]   (13)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.polyline import resample_by_arc_length
from .attributes import ROAD_CLASSES

NUM_ATTRIBUTES = len(ROAD_CLASSES) + 5


@dataclass(frozen=True)
class SDEncoding:
    points: np.ndarray  # [m', N, 2] float32
    attributes: np.ndarray  # [m', 13] float32
    mask: np.ndarray  # [m'] bool, True = a real polyline


def attribute_vector(
    road_class_index: int, lanes: int, oneway: bool, bridge: bool = False, tunnel: bool = False
) -> np.ndarray:
    a = np.zeros(NUM_ATTRIBUTES, dtype=np.float32)
    a[road_class_index] = 1.0
    if lanes > 0:
        a[len(ROAD_CLASSES)] = min(lanes, 8) / 4.0
        a[len(ROAD_CLASSES) + 1] = 1.0
    a[len(ROAD_CLASSES) + 2] = float(oneway)
    a[len(ROAD_CLASSES) + 3] = float(bridge)
    a[len(ROAD_CLASSES) + 4] = float(tunnel)
    return a


def encode_sd(
    polylines: list[np.ndarray], attributes: list[np.ndarray], max_polylines: int = 64, num_points: int = 11
) -> SDEncoding:
    """Polylines ``[K_i, 2]`` with attribute vectors → fixed-size arrays, nearest polylines first."""
    pts = np.zeros((max_polylines, num_points, 2), dtype=np.float32)
    att = np.zeros((max_polylines, NUM_ATTRIBUTES), dtype=np.float32)
    mask = np.zeros(max_polylines, dtype=bool)
    usable = [i for i, p in enumerate(polylines) if len(p) >= 2]
    dist = [float(np.min(np.hypot(polylines[i][:, 0], polylines[i][:, 1]))) for i in usable]
    for slot, i in enumerate([usable[k] for k in np.argsort(dist, kind="stable")][:max_polylines]):
        pts[slot] = resample_by_arc_length(np.asarray(polylines[i], dtype=np.float64), num_points)
        att[slot] = attributes[i]
        mask[slot] = True
    return SDEncoding(pts, att, mask)
