"""The check picture of ``smart sat register``: one frame's crop with its HD lanes drawn, as the imagery has it
(left) and corrected by the area's estimated offset (right), with each lane's marking template (where the markings
should run) in red. Registered imagery puts the painted lines on the red ones."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import RegistrationError
from ..raster.satellite_crop import write_rgb_png
from .crop_correction import shift_crop
from .marking_correlation import marking_template


def best_frame(rows: list[dict]) -> dict:
    """The row with the most lane-marking template (lanes outside intersections) to look at."""
    if not rows:
        raise RegistrationError("no frames to draw: the area has none")

    def weight(r: dict) -> int:
        inter = r.get("lane_is_intersection") or [False] * len(r["lane_points"])
        return sum(len(p) for p, i in zip(r["lane_points"], inter) if not i)

    return max(rows, key=weight)


def _draw(bgr: np.ndarray, row: dict) -> np.ndarray:
    res = float(row["sat_res_m_per_px"])
    inter = row.get("lane_is_intersection") or [False] * len(row["lane_points"])
    out = bgr.copy()
    template = marking_template(row["lane_points"], inter, (bgr.shape[0], bgr.shape[1]), res)
    out[template > 0.3] = (0, 0, 255)
    for lane in row["lane_points"]:
        xy = np.asarray(lane, np.float64)[:, :2]
        px = np.stack([(25.0 - xy[:, 1]) / res, (50.0 - xy[:, 0]) / res], axis=1)
        cv2.polylines(out, [np.round(px * 16).astype(np.int32)], False, (0, 255, 0), 1, cv2.LINE_AA, 4)
    return out


def write_before_after(row: dict, offset_m: tuple[float, float] | None, path: str | Path) -> None:
    """``path`` (PNG): the crop with lanes, uncorrected | corrected by ``offset_m`` (None: the same crop twice)."""
    bgr = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR) if row.get("sat_jpeg") else None
    if bgr is None:
        raise RegistrationError(f"frame {row.get('frame_id')}: sat_jpeg is empty or does not decode as a JPEG")
    after = bgr if offset_m is None else shift_crop(bgr, row, offset_m)
    gap = np.full((bgr.shape[0], 8, 3), 255, np.uint8)
    both = np.concatenate([_draw(bgr, row), gap, _draw(after, row)], axis=1)
    write_rgb_png(path, cv2.cvtColor(both, cv2.COLOR_BGR2RGB))
