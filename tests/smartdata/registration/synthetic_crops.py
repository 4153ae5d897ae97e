"""Shard rows whose crops show four lanes' markings drawn a known city offset away, seen from a given heading, on
noisy asphalt with darker blobs (cars' shadows): what the registration tests estimate from and correct."""

from __future__ import annotations

import cv2
import numpy as np

RES_M = 0.2
H, W = 500, 250  # 100 m × 50 m
LANE_Y_M = (-5.25, -1.75, 1.75, 5.25)  # four lanes along the ego x axis
OFFSET_M = (1.2, -0.8)  # east, north: where the imagery shows a map point, relative to it
SOURCE = "simulated:test"


def ego_shift(east_m: float, north_m: float, yaw: float) -> tuple[float, float]:
    c, s = np.cos(yaw), np.sin(yaw)
    return c * east_m + s * north_m, -s * east_m + c * north_m


def lanes_m() -> np.ndarray:
    x = np.linspace(-50, 50, 11)
    return np.stack([np.stack([x, np.full(11, y), np.zeros(11)], axis=1) for y in LANE_Y_M]).astype(np.float32)


def crop(yaw: float, offset_m: tuple[float, float] = OFFSET_M, seed: int = 0) -> np.ndarray:
    """A BGR crop of the four lanes' markings (dashed between lanes, solid at the edges) drawn shifted by the
    city offset seen from heading ``yaw``."""
    rng = np.random.default_rng(seed)
    img = np.clip(0.3 + 0.05 * rng.standard_normal((H, W)), 0, 1).astype(np.float32)
    dx, dy = ego_shift(*offset_m, yaw)
    for i, y in enumerate(sorted({yy + s for yy in LANE_Y_M for s in (-1.75, 1.75)})):
        col = (25 - (y + dy)) / RES_M
        solid = i in (0, 4)
        for x0 in np.arange(-50, 50, 1.0 if solid else 6.0):
            x1 = x0 + (1.0 if solid else 3.0)
            r0, r1 = (50 - (x1 + dx)) / RES_M, (50 - (x0 + dx)) / RES_M
            p0 = (int(round(col * 16)), int(round(r0 * 16)))
            p1 = (int(round(col * 16)), int(round(r1 * 16)))
            cv2.line(img, p0, p1, 0.9, 1, cv2.LINE_AA, 4)
    for _ in range(12):  # shadows, offset one way in the city frame like real ones
        r, c = rng.integers(20, H - 20), rng.integers(20, W - 20)
        cv2.circle(img, (int(c), int(r)), 8, 0.12, -1)
    return cv2.cvtColor((img * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


def row(yaw: float, i: int, city: str = "SIM", offset_m: tuple[float, float] = OFFSET_M) -> dict:
    ok, jpeg = cv2.imencode(".jpg", crop(yaw, offset_m, seed=i), [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    return {
        "frame_id": f"f{i:03d}",
        "city": city,
        "sat_source": SOURCE,
        "city_heading_rad": yaw,
        "sat_jpeg": jpeg.tobytes(),
        "sat_res_m_per_px": RES_M,
        "lane_points": lanes_m().tolist(),
        "lane_is_intersection": [False] * len(LANE_Y_M),
    }


def rows_of_many_headings(n: int, seed: int, city: str = "SIM", offset_m: tuple[float, float] = OFFSET_M) -> list:
    yaws = np.random.default_rng(seed).uniform(-np.pi, np.pi, n)
    return [row(y, i, city, offset_m) for i, y in enumerate(yaws)]
