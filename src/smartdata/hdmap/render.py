"""A picture of an HD map: lanes and successor links over a metric grid (cv2), for ``smart hdmap show``.

Local frame, x right, y up; ``px_per_m`` is chosen so the longer side is at most ``max_size_px``. Grid lines
every ``grid_m`` metres (labelled), vehicle lanes white with an arrow head at their end, bike lanes green,
intersection lanes orange, successor links (end of a lane → start of its successor) cyan.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ..atomic import atomic_write_bytes
from .lane_map import LaneMap

BACKGROUND = (32, 32, 32)
GRID = (70, 70, 70)
LANE = (235, 235, 235)
BIKE = (90, 200, 90)
INTERSECTION = (60, 160, 255)
LINK = (255, 220, 0)
MARGIN_PX = 40


def render_map(lane_map: LaneMap, max_size_px: int = 2000, grid_m: float | None = None) -> np.ndarray:
    """A BGR image ``[H, W, 3]`` uint8 of the map."""
    lanes = lane_map.hd_map.lane_segments
    lines = {k: ls.centerline()[:, :2] for k, ls in lanes.items()}
    pts = np.concatenate(list(lines.values()))
    x0, y0 = pts.min(axis=0)
    x1, y1 = pts.max(axis=0)
    span = max(x1 - x0, y1 - y0, 1.0)
    scale = (max_size_px - 2 * MARGIN_PX) / span
    w = int(math.ceil((x1 - x0) * scale)) + 2 * MARGIN_PX
    h = int(math.ceil((y1 - y0) * scale)) + 2 * MARGIN_PX
    img = np.full((h, w, 3), BACKGROUND, np.uint8)

    def to_px(xy: np.ndarray) -> np.ndarray:
        return np.stack([MARGIN_PX + (xy[:, 0] - x0) * scale, h - MARGIN_PX - (xy[:, 1] - y0) * scale], 1)

    grid_m = grid_m or 10.0 ** math.floor(math.log10(span / 5))
    for gx in np.arange(math.floor(x0 / grid_m) * grid_m, x1 + grid_m, grid_m):
        u = int(round(to_px(np.array([[gx, y0]]))[0, 0]))
        cv2.line(img, (u, 0), (u, h), GRID, 1)
        cv2.putText(img, f"{gx:.0f}", (u + 2, h - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, GRID, 1, cv2.LINE_AA)
    for gy in np.arange(math.floor(y0 / grid_m) * grid_m, y1 + grid_m, grid_m):
        v = int(round(to_px(np.array([[x0, gy]]))[0, 1]))
        cv2.line(img, (0, v), (w, v), GRID, 1)
        cv2.putText(img, f"{gy:.0f}", (4, v - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.4, GRID, 1, cv2.LINE_AA)
    for k, ls in lanes.items():
        a = to_px(lines[k][-1:])[0]
        for s in ls.successors:
            b = to_px(lines[s][:1])[0]
            cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), LINK, 1, cv2.LINE_AA)
    for k, ls in lanes.items():
        color = BIKE if ls.lane_type == "BIKE" else INTERSECTION if ls.is_intersection else LANE
        px = to_px(lines[k]).round().astype(np.int32)
        cv2.polylines(img, [px.reshape(-1, 1, 2)], False, color, 1, cv2.LINE_AA)
        if len(px) >= 2 and np.any(px[-1] != px[-2]):
            tail, tip = px[max(0, len(px) - 3)], px[-1]
            cv2.arrowedLine(
                img, (int(tail[0]), int(tail[1])), (int(tip[0]), int(tip[1])), color, 1, cv2.LINE_AA, tipLength=0.5
            )
    label = f"{Path(lane_map.path).name} ({lane_map.format}), grid {grid_m:g} m"
    cv2.putText(img, label, (MARGIN_PX, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, LANE, 1, cv2.LINE_AA)
    return img


def write_map_png(lane_map: LaneMap, out: str | Path, max_size_px: int = 2000) -> Path:
    ok, buf = cv2.imencode(".png", render_map(lane_map, max_size_px))
    if not ok:
        raise RuntimeError("cv2 could not encode the PNG")
    out = Path(out)
    atomic_write_bytes(out, buf.tobytes())
    return out
