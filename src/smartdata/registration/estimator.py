"""One imagery offset per area (city, imagery source) from its frames, with the evidence that it is determined.

**Estimate.** Each usable frame's marking correlation (``marking_correlation.frame_correlation``, standardised) is
read at the ego shift R(−yaw)·(o − a) of every candidate city offset o on a ``grid_step_m`` grid within
±``max_offset_m`` (a: the offset the build already applied to that frame's crop, 0 for most datasets); the mean over
the frames is the area's score map S(o), its maximum (refined to a fraction of the grid step by a parabola through
the neighbours on each axis) the estimate.

**Confidence** (``AreaEstimate``), and when an area gets no offset:

* ``n_frames``: frames with marking-template pixels; fewer than ``MIN_FRAMES`` → undetermined.
* ``peak_sharpness``: S at the peak minus the best S at least ``SECOND_PEAK_M`` away (per-frame standard
  deviations). Frames of one drive in one heading fix only the offset across the road, and lanes of one width
  repeat it every lane: S then has a ridge or a second peak as high as the first. Below ``MIN_SHARPNESS`` →
  undetermined (measured: simulated worlds of 144 frames 0.76–1.36; the real sample's one-drive cities ≤ 0.2).
* ``halves_m``: the distance between the estimates of the first and the second half of the frames (in frame-id
  order: drive by drive); above ``MAX_HALVES_M`` → undetermined.
* ``bootstrap_m``: the 90th percentile distance of the estimates of ``BOOTSTRAP_DRAWS`` resamples of the frames
  (seeded) from the estimate (reported, not a gate).
* a peak on the edge of the search box → undetermined (the offset may lie beyond it).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .marking_correlation import frame_correlation, read_at_city_offsets

MIN_FRAMES = 20
MIN_SHARPNESS = 0.3
SECOND_PEAK_M = 1.0
MAX_HALVES_M = 0.5
BOOTSTRAP_DRAWS = 20


@dataclass(frozen=True)
class AreaEstimate:
    """The offset of one area's imagery against its HD map: the imagery shows a map point at (its position +
    (east_m, north_m)), city frame; None when the frames do not determine it (``reason`` says why)."""

    city: str
    sat_source: str
    east_m: float | None
    north_m: float | None
    n_frames: int
    peak_sharpness: float
    halves_m: float
    bootstrap_m: float
    reason: str = ""  # empty when determined

    @property
    def determined(self) -> bool:
        return self.east_m is not None and self.north_m is not None


@dataclass(frozen=True)
class EstimatorSettings:
    max_shift_m: float = 3.0  # pixel shifts of each frame's correlation map (beyond the largest offset searched)
    grid_step_m: float = 0.05
    max_offset_m: float = 2.5  # offsets are searched within ± this, east and north
    min_frames: int = MIN_FRAMES
    min_sharpness: float = MIN_SHARPNESS
    max_halves_m: float = MAX_HALVES_M


def _applied(row: dict) -> tuple[float, float]:
    return float(row.get("sat_offset_east_m") or 0.0), float(row.get("sat_offset_north_m") or 0.0)


def area_key(row: dict) -> tuple[str, str]:
    return str(row.get("city", "")), str(row.get("sat_source", ""))


def estimate_areas(rows: Iterable[dict], settings: EstimatorSettings | None = None) -> list[AreaEstimate]:
    """``rows`` (shard rows with ``frame_id``, ``city``, ``sat_source``, ``city_heading_rad``, ``sat_jpeg``,
    ``sat_res_m_per_px``, ``lane_points``, ``lane_is_intersection``, optionally the applied ``sat_offset_*_m``)
    → one ``AreaEstimate`` per (city, imagery source), sorted."""
    cfg = settings or EstimatorSettings()
    grid = np.arange(-cfg.max_offset_m, cfg.max_offset_m + 1e-9, cfg.grid_step_m)
    east, north = np.meshgrid(grid, grid, indexing="ij")
    maps: dict[tuple[str, str], list[tuple[str, np.ndarray]]] = {}
    for row in rows:
        key = area_key(row)
        corr = frame_correlation(row, cfg.max_shift_m)
        if corr is None:
            maps.setdefault(key, [])
            continue
        ae, an = _applied(row)
        res, yaw = float(row["sat_res_m_per_px"]), float(row["city_heading_rad"])
        maps.setdefault(key, []).append(
            (str(row["frame_id"]), read_at_city_offsets(corr, res, yaw, east - ae, north - an))
        )
    return [_area(city, src, frames, grid, cfg) for (city, src), frames in sorted(maps.items())]


def _peak(score: np.ndarray, grid: np.ndarray) -> tuple[float, float, bool]:
    """(east, north) of the maximum, refined by a parabola on each axis; True when it lies on the box's edge."""
    i, j = np.unravel_index(int(np.argmax(score)), score.shape)
    step = float(grid[1] - grid[0])
    edge = i in (0, len(grid) - 1) or j in (0, len(grid) - 1)

    def refine(lo: float, mid: float, hi: float) -> float:
        den = lo - 2 * mid + hi
        return float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5)) if den < 0 else 0.0

    di = refine(score[i - 1, j], score[i, j], score[i + 1, j]) if 0 < i < len(grid) - 1 else 0.0
    dj = refine(score[i, j - 1], score[i, j], score[i, j + 1]) if 0 < j < len(grid) - 1 else 0.0
    return float(grid[i]) + di * step, float(grid[j]) + dj * step, edge


def _area(
    city: str, src: str, frames: list[tuple[str, np.ndarray]], grid: np.ndarray, cfg: EstimatorSettings
) -> AreaEstimate:
    n = len(frames)
    if n < cfg.min_frames:
        return AreaEstimate(
            city, src, None, None, n, 0.0, 0.0, 0.0,
            f"{n} usable frames (with lanes outside intersections), fewer than the {cfg.min_frames} an estimate needs",
        )  # fmt: skip
    frames = sorted(frames, key=lambda f: f[0])
    stack = np.stack([m for _, m in frames])  # [F, G, G]
    mean = stack.mean(axis=0)
    e, nn, edge = _peak(mean, grid)
    east, north = np.meshgrid(grid, grid, indexing="ij")
    far = np.hypot(east - e, north - nn) >= SECOND_PEAK_M
    sharpness = float(mean.max() - mean[far].max()) if far.any() else float(mean.max() - mean.min())
    h1 = _peak(stack[: n // 2].mean(axis=0), grid)
    h2 = _peak(stack[n // 2 :].mean(axis=0), grid)
    halves = float(np.hypot(h1[0] - h2[0], h1[1] - h2[1]))
    rng = np.random.default_rng(0)
    draws = [_peak(stack[rng.integers(0, n, n)].mean(axis=0), grid) for _ in range(BOOTSTRAP_DRAWS)]
    boot = float(np.quantile([np.hypot(d[0] - e, d[1] - nn) for d in draws], 0.9))
    reason = ""
    if edge:
        reason = f"the best offset lies on the edge of the ±{cfg.max_offset_m:g} m search; it may lie beyond it"
    elif sharpness < cfg.min_sharpness:
        reason = (
            f"the correlation peak is not distinct (sharpness {sharpness:.2f} < {cfg.min_sharpness:g}: another "
            f"offset ≥ {SECOND_PEAK_M:g} m away scores almost as well); frames from more drives and headings are needed"
        )
    elif halves > cfg.max_halves_m:
        reason = (
            f"the two halves of the frames disagree by {halves:.2f} m (> {cfg.max_halves_m:g} m); frames from more "
            "drives and headings are needed"
        )
    if reason:
        return AreaEstimate(city, src, None, None, n, round(sharpness, 3), round(halves, 3), round(boot, 3), reason)
    return AreaEstimate(city, src, round(e, 3), round(nn, 3), n, round(sharpness, 3), round(halves, 3), round(boot, 3))
