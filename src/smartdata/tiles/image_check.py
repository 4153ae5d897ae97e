"""Cheap, strict checks that tile bytes are a complete image of the expected size."""

from __future__ import annotations

import cv2
import numpy as np

JPEG_MAGIC = b"\xff\xd8\xff"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
WEBP_MAGIC = b"RIFF"


def looks_complete(data: bytes) -> bool:
    """Magic number and end marker present (catches truncated bodies and HTML error pages)."""
    if data.startswith(JPEG_MAGIC):
        return data.rstrip(b"\x00").endswith(b"\xff\xd9")
    if data.startswith(PNG_MAGIC):
        return b"IEND" in data[-16:]
    if data.startswith(WEBP_MAGIC) and data[8:12] == b"WEBP":
        return len(data) >= 8 + int.from_bytes(data[4:8], "little")
    return False


def decode_tile(data: bytes, tile_size_px: int | None = None) -> np.ndarray | None:
    """RGB uint8 ``[T, T, 3]``, or None when the bytes are not a complete image of the expected size."""
    if not looks_complete(data):
        return None
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        return None
    if tile_size_px is not None and img.shape[:2] != (tile_size_px, tile_size_px):
        return None
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
