"""A picture of one frame: the satellite crop, SD polylines, and ground-truth lanes with direction arrows."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from ..errors import SmartDataError
from ..raster.bev_grid import BEVGrid
from ..raster.satellite_crop import write_rgb_png

LANE_COLORS = {"VEHICLE": (40, 220, 255), "BUS": (255, 120, 40), "BIKE": (90, 255, 90)}


def _px(grid: BEVGrid, pts: np.ndarray, scale: float) -> np.ndarray:
    r, c = grid.ego_to_pixel(pts[:, 0], pts[:, 1])
    return np.stack([(c + 0.5) * scale, (r + 0.5) * scale], axis=1)


def render_frame(row: dict, scale: float = 2.0, extra_lanes: Sequence[npt.ArrayLike] | None = None) -> np.ndarray:
    """RGB image (H·scale, W·scale): crop, SD polylines (yellow), GT lanes (cyan, arrows), predictions (magenta).

    Predictions are drawn when ``extra_lanes`` is given.
    """
    bgr = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise SmartDataError(f"frame {row.get('frame_id')}: sat_jpeg is empty or does not decode as a JPEG")
    img = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    grid = BEVGrid(round(float(row.get("sat_res_m_per_px") or 0.2), 6))
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    img = (img * 0.8).astype(np.uint8)
    for pts in row["sd_points"]:
        p = _px(grid, np.asarray(pts, np.float64), scale)
        cv2.polylines(img, [np.round(p * 16).astype(np.int32)], False, (255, 230, 0), 2, cv2.LINE_AA, 4)
    for pts, t in zip(row["lane_points"], row["lane_type"]):
        p = _px(grid, np.asarray(pts, np.float64)[:, :2], scale)
        color = LANE_COLORS.get(t, (255, 255, 255))
        cv2.polylines(img, [np.round(p * 16).astype(np.int32)], False, color, 2, cv2.LINE_AA, 4)
        m = len(p) // 2
        d = p[min(m + 1, len(p) - 1)] - p[max(m - 1, 0)]
        if np.hypot(*d) > 1e-6:  # a fixed-size arrow head at the middle, pointing along the lane
            d = d / np.hypot(*d) * 7 * scale
            tail, head = p[m] - d, p[m] + d
            cv2.arrowedLine(
                img, tuple(int(v) for v in tail), tuple(int(v) for v in head), color, 2, cv2.LINE_AA, tipLength=0.5
            )
    for pts in extra_lanes or []:
        p = _px(grid, np.asarray(pts, np.float64)[:, :2], scale)
        cv2.polylines(img, [np.round(p * 16).astype(np.int32)], False, (255, 60, 220), 2, cv2.LINE_AA, 4)
    label = f"{row['frame_id']}  {row.get('city', '')}  {row.get('sat_source', '').split(':')[0]}"
    cv2.putText(img, label[:60], (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def write_preview(
    row: dict, path: str | Path, scale: float = 2.0, extra_lanes: Sequence[npt.ArrayLike] | None = None
) -> None:
    write_rgb_png(path, render_frame(row, scale, extra_lanes))
