"""The pixels of one georeferenced image: its size from the header, RGB windows from a per-process cache.

- Size: read from the header (PNG ``IHDR``, JPEG ``SOFn``, TIFF via ``tifffile``), so that a folder of large
  images is indexed without decoding any.
- Windows: an uncompressed, untiled 8-bit TIFF is memory-mapped (``tifffile.memmap``) and a window reads only
  its own rows; any other image is decoded once (OpenCV) and kept in a per-process LRU of at most
  ``DECODED_CACHE_BYTES``, so the frames of one build decode each image once per worker.
- Pixel values: RGB uint8. Grey images are repeated into three channels, an alpha channel is dropped; 16-bit
  images are scaled by 255 / (the image's largest value), one scale for the whole image.
"""

from __future__ import annotations

import struct
import threading
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np
import tifffile

from ..errors import InputFileError

DECODED_CACHE_BYTES = 768 * 2**20
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff")
TIFF_SUFFIXES = (".tif", ".tiff")
_SOF_MARKERS = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def image_size_px(path: Path) -> tuple[int, int]:
    """(width, height) from the file's header (InputFileError when it is not a PNG, JPEG or TIFF)."""
    if path.suffix.lower() in TIFF_SUFFIXES:
        try:
            with tifffile.TiffFile(path) as tif:
                page = tif.pages.first
                return int(page.imagewidth), int(page.imagelength)
        except (tifffile.TiffFileError, OSError, ValueError) as exc:
            raise InputFileError(path, f"not a readable TIFF file ({str(exc)[:120]})") from None
    try:
        with open(path, "rb") as fh:
            head = fh.read(32)
            if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
                w, h = struct.unpack(">II", head[16:24])
                return int(w), int(h)
            if head.startswith(b"\xff\xd8"):
                fh.seek(2)
                return _jpeg_size(fh.read(), path)
    except OSError as exc:
        raise InputFileError(path, f"cannot read the image ({exc.strerror})") from None
    raise InputFileError(path, "not a PNG, JPEG or TIFF image")


def _jpeg_size(data: bytes, path: Path) -> tuple[int, int]:
    i = 0
    while i + 4 <= len(data):
        if data[i] != 0xFF:
            break
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0x01, *range(0xD0, 0xD8)):  # standalone markers
            i += 2
            continue
        (length,) = struct.unpack(">H", data[i + 2 : i + 4])
        if marker in _SOF_MARKERS and i + 9 <= len(data):
            h, w = struct.unpack(">HH", data[i + 5 : i + 9])
            return int(w), int(h)
        i += 2 + length
    raise InputFileError(path, "a JPEG without a frame header (SOF): truncated or not a JPEG")


def to_rgb8(img: np.ndarray, bgr: bool, scale: float | None = None) -> np.ndarray:
    """RGB uint8 ``[H, W, 3]`` of a grey, RGB(A) or BGR(A) array of 8 or 16 bits."""
    if img.ndim == 2:
        img = img[:, :, None]
    img = img[:, :, :3]
    if img.dtype != np.uint8:
        img = np.clip(img.astype(np.float32) * (scale if scale is not None else 1.0), 0, 255).astype(np.uint8)
    if img.shape[2] == 1:
        return np.ascontiguousarray(np.repeat(img, 3, axis=2))
    if img.shape[2] == 2:  # grey + alpha
        return np.ascontiguousarray(np.repeat(img[:, :, :1], 3, axis=2))
    return np.ascontiguousarray(img[:, :, ::-1] if bgr else img)


class ImagePixels:
    """RGB windows of one image file (memory-mapped or decoded once per process)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._mapped: np.ndarray | None = None
        if path.suffix.lower() in TIFF_SUFFIXES:
            try:
                mapped = tifffile.memmap(path, mode="r")
            except (ValueError, tifffile.TiffFileError, OSError):
                mapped = None  # compressed, tiled or in another byte order: decoded instead
            if mapped is not None and mapped.dtype == np.uint8 and mapped.ndim in (2, 3):
                self._mapped = mapped

    @property
    def memory_mapped(self) -> bool:
        return self._mapped is not None

    def window(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """RGB uint8 ``[y1 − y0, x1 − x0, 3]``: columns x0…x1−1, rows y0…y1−1 (inside the image)."""
        if self._mapped is not None:
            return to_rgb8(np.asarray(self._mapped[y0:y1, x0:x1]), bgr=False)
        return _decoded(self.path)[y0:y1, x0:x1]


_CACHE: OrderedDict[tuple[str, int, int], np.ndarray] = OrderedDict()
_LOCK = threading.Lock()


def _decoded(path: Path) -> np.ndarray:
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    with _LOCK:
        img = _CACHE.get(key)
        if img is not None:
            _CACHE.move_to_end(key)
            return img
    img = decode_image(path)
    with _LOCK:
        _CACHE[key] = img
        while sum(v.nbytes for v in _CACHE.values()) > DECODED_CACHE_BYTES and len(_CACHE) > 1:
            _CACHE.popitem(last=False)
    return img


def decode_image(path: Path) -> np.ndarray:
    """The whole image as RGB uint8 (InputFileError naming the file when OpenCV cannot decode it)."""
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise InputFileError(path, "cannot decode the image (truncated, or a format OpenCV does not read)")
    if raw.dtype not in (np.uint8, np.uint16):
        raise InputFileError(path, f"pixels of type {raw.dtype} are not supported: convert the image to 8 or 16 bits")
    scale = 255.0 / max(1, int(raw.max())) if raw.dtype == np.uint16 else None
    return to_rgb8(raw, bgr=True, scale=scale)
