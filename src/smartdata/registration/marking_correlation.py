"""One frame's evidence for an imagery offset: the crop's lane markings correlated with where the GT lanes say they
should be, at every pixel shift, and that map read at the ego shift of a city-frame offset.

Aerial imagery sits a metre or two off an HD map's survey frame, the same way over a whole area. The crops are cut
in the ego frame, so a fixed city offset o (the imagery shows a map point p at p + o) shows up in each crop as the
ego shift R(−yaw)·o, whose direction turns with the ego heading.

In each frame the GT lanes outside intersections say where the markings should be, ``half_width_m`` either side of
every centreline (``marking_template``). The crop's thin bright structures (grey-level top-hat, ``TOPHAT_M``) are
correlated with that template at every pixel shift within ``max_shift_m`` (``frame_correlation``, standardised).
Shadows (cast one way over a whole city) bias a darkness-based estimate; thin markings do not.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, overload

import cv2
import numpy as np

from ..errors import RegistrationError
from ..geometry.region import DEFAULT_REGION, EgoRegion

TOPHAT_M = 1.4  # structures thinner than this and brighter than around them: lane markings
MIN_TEMPLATE_PX = 50  # frames with fewer marking-template pixels (no lanes outside intersections) are skipped
HALF_WIDTH_M = 1.7  # markings are looked for this far either side of a lane centreline


@overload
def ego_shift_m(east_m: float, north_m: float, city_heading_rad: float) -> tuple[float, float]: ...
@overload
def ego_shift_m(east_m: np.ndarray, north_m: np.ndarray, city_heading_rad: float) -> tuple[np.ndarray, np.ndarray]: ...
def ego_shift_m(east_m: Any, north_m: Any, city_heading_rad: float) -> tuple[Any, Any]:
    """A city-frame offset in the ego frame of a crop: R(−yaw)·o (x forward, y left); floats or arrays."""
    c, s = np.cos(city_heading_rad), np.sin(city_heading_rad)
    return (c * east_m + s * north_m, -s * east_m + c * north_m)


def decode_gray(row: dict) -> np.ndarray:
    """The row's ``sat_jpeg`` as [H, W] float32 grey levels in [0, 1]."""
    img = None
    if row.get("sat_jpeg"):
        img = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise RegistrationError(f"frame {row.get('frame_id')}: sat_jpeg is empty or does not decode as a JPEG")
    return img.astype(np.float32) / 255.0


def marking_template(
    lanes_m: Sequence[np.ndarray] | np.ndarray,
    is_intersection: Sequence[bool],
    hw: tuple[int, int],
    res_m: float,
    half_width_m: float = HALF_WIDTH_M,
    region: EgoRegion = DEFAULT_REGION,
) -> np.ndarray:
    """[H, W] float32: lines ``half_width_m`` either side of every lane outside intersections (where markings run)."""
    out = np.zeros(hw, np.float32)
    for lane, inter in zip(lanes_m, is_intersection):
        if inter:
            continue
        xy = np.asarray(lane, np.float64)[:, :2]
        if len(xy) < 2:
            continue
        t = np.gradient(xy, axis=0)
        t /= np.linalg.norm(t, axis=1, keepdims=True) + 1e-9
        normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
        for side in (-half_width_m, half_width_m):
            b = xy + side * normal
            px = np.stack([(region.y_max_m - b[:, 1]) / res_m, (region.x_max_m - b[:, 0]) / res_m], axis=1)
            cv2.polylines(out, [np.round(px * 16).astype(np.int32)], False, 1.0, 1, cv2.LINE_AA, 4)
    return out


def marking_response(gray: np.ndarray, res_m: float) -> np.ndarray:
    """[H, W] float32: the grey-level top-hat of the crop (thin bright structures: markings)."""
    k = max(3, int(round(TOPHAT_M / res_m)) | 1)
    return cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))


def frame_correlation(row: dict, max_shift_m: float = 3.0, half_width_m: float = HALF_WIDTH_M) -> np.ndarray | None:
    """[2S + 1, 2S + 1] standardised correlation of the crop's markings with the template, shifted by (i − S, j − S)
    pixels (rows, columns), S = ⌈max_shift_m / res⌉; None when the frame has too few template pixels."""
    try:
        res = float(row["sat_res_m_per_px"])
        lanes = [np.asarray(lane, np.float32) for lane in row["lane_points"]]
    except (KeyError, TypeError) as exc:
        raise RegistrationError(f"frame {row.get('frame_id')}: registration needs {exc} in the shard row") from None
    gray = decode_gray(row)
    inter = row.get("lane_is_intersection") or [False] * len(lanes)
    template = marking_template(lanes, inter, (gray.shape[0], gray.shape[1]), res, half_width_m)
    if template.sum() < MIN_TEMPLATE_PX:
        return None
    s = int(np.ceil(max_shift_m / res))
    padded = cv2.copyMakeBorder(marking_response(gray, res), s, s, s, s, cv2.BORDER_REPLICATE)
    corr = cv2.matchTemplate(padded, template, cv2.TM_CCORR) / template.sum()
    return np.asarray((corr - corr.mean()) / (corr.std() + 1e-9), np.float32)


def read_at_city_offsets(
    corr: np.ndarray, res_m: float, city_heading_rad: float, east_m: np.ndarray, north_m: np.ndarray
) -> np.ndarray:
    """A frame's pixel-shift map ``corr`` [2S + 1, 2S + 1] (``frame_correlation``) read (bilinearly) at the ego shift
    R(−yaw)·o of every city offset o = (``east_m``, ``north_m``) (arrays of one shape, metres) → that shape."""
    s = (corr.shape[0] - 1) // 2
    dx, dy = ego_shift_m(east_m, north_m, city_heading_rad)
    rows_px = (-dx / res_m + s).astype(np.float32)  # a shift of dx metres forward is −dx / res rows
    cols_px = (-dy / res_m + s).astype(np.float32)
    return cv2.remap(corr.astype(np.float32), cols_px, rows_px, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
