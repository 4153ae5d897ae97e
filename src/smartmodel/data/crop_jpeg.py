"""The satellite crop of a shard row (``sat_jpeg``), decoded at full resolution, with an error that names the frame."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import DataError


def decode_jpeg(row: dict, flags: int = cv2.IMREAD_COLOR) -> np.ndarray:
    """The row's ``sat_jpeg`` at full resolution (BGR, or grey with ``cv2.IMREAD_GRAYSCALE``), uint8."""
    img = None
    if row.get("sat_jpeg"):
        img = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), flags)
    if img is None:
        raise DataError(f"frame {row['frame_id']}: sat_jpeg is empty or does not decode as a JPEG")
    return img
