"""Each city's imagery offset against the HD map, estimated from the training split, and crops corrected by it
(``[model] register_imagery``).

Aerial imagery is not registered to HD maps to the metre: web tiles over a city sit a metre or two off its survey
frame, the same way over a whole area (the simulated worlds draw their imagery shifted by 0–2 m per world, as
``smartdata.sim.aerial_renderer`` says; world 11's offset is 1.75 m, more than DET_l's 1 m threshold). The crops are
cut in the ego frame, so a fixed city offset o shows up in each crop as R(−yaw)·o: a shift whose direction turns
with the ego heading, which a network cannot undo from the pixels.

**Estimate** (``estimate_offsets``): in each training frame the GT lanes outside intersections say where the
lane markings should be, ``half_width_m`` either side of every centreline. The crop's thin bright structures
(grey-level top-hat, ``TOPHAT_M``) are correlated with that template at every pixel shift within ``max_shift_m``;
each frame's correlation map (standardised) is read at the ego shift R(−yaw)·o of every city offset o on a
``grid_step_m`` grid and summed over the frames; the maximum is the estimate. Shadows (cast one way over a whole
city) bias a darkness-based estimate; thin markings do not. On the worlds of the README: world 11 (1.314, −1.154)
m → estimated (1.40, −1.25); world 23 (0.777, 0.050) → (0.80, 0.00), from 400 frames in about two seconds.

**Correction** (``register_crop``): a crop whose city has an offset is resampled so that the pixel at ego point p
shows what the imagery shows at p + R(−yaw)·o (edges replicated over the ≤ 2 m strip that has no pixels).

Offsets are stored in the model configuration (``[model] imagery_offsets_m``: (city, east m, north m) each), so
``smart predict`` and every loader correct a model's crops the way it was trained; frames of other cities are
not touched.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

import cv2
import numpy as np

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

from ..errors import DataError
from .crop_jpeg import decode_jpeg

if TYPE_CHECKING:
    from ..config import ModelConfig

TOPHAT_M = 1.4  # structures thinner than this and brighter than around them: lane markings
MIN_TEMPLATE_PX = 50  # frames with fewer marking-template pixels (no lanes outside intersections) are skipped
MIN_FRAMES = 20  # a city needs this many usable frames for an estimate
REGISTRATION_FRAMES = 400  # training frames read per run for the estimate (file order)
COLUMNS = [
    "frame_id",
    "city",
    "city_heading_rad",
    "sat_jpeg",
    "sat_res_m_per_px",
    "lane_points",
    "lane_is_intersection",
]


@dataclass(frozen=True)
class ImageryOffset:
    city: str
    east_m: float  # the imagery shows a map point at (its position + this), city frame
    north_m: float
    n_frames: int  # frames the estimate used

    def as_setting(self) -> tuple[str, float, float]:
        return (self.city, round(self.east_m, 3), round(self.north_m, 3))


@overload
def ego_shift_m(east_m: float, north_m: float, city_heading_rad: float) -> tuple[float, float]: ...
@overload
def ego_shift_m(east_m: np.ndarray, north_m: np.ndarray, city_heading_rad: float) -> tuple[np.ndarray, np.ndarray]: ...
def ego_shift_m(east_m: Any, north_m: Any, city_heading_rad: float) -> tuple[Any, Any]:
    """A city-frame offset in the ego frame of a crop: R(−yaw)·o (x forward, y left); floats or arrays."""
    c, s = np.cos(city_heading_rad), np.sin(city_heading_rad)
    return (c * east_m + s * north_m, -s * east_m + c * north_m)


def marking_template(
    lanes_m: Sequence[np.ndarray] | np.ndarray,
    is_intersection: Sequence[bool],
    hw: tuple[int, int],
    res_m: float,
    half_width_m: float = 1.7,
    region: EgoRegion = DEFAULT_REGION,
) -> np.ndarray:
    """[H, W] float32: lines ``half_width_m`` either side of every lane outside intersections (where markings run)."""
    out = np.zeros(hw, np.float32)
    for lane, inter in zip(lanes_m, is_intersection):
        if inter:
            continue
        xy = np.asarray(lane, np.float64)[:, :2]
        t = np.gradient(xy, axis=0)
        t /= np.linalg.norm(t, axis=1, keepdims=True) + 1e-9
        normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
        for side in (-half_width_m, half_width_m):
            b = xy + side * normal
            px = np.stack([(region.y_max_m - b[:, 1]) / res_m, (region.x_max_m - b[:, 0]) / res_m], axis=1)
            cv2.polylines(out, [np.round(px * 16).astype(np.int32)], False, 1.0, 1, cv2.LINE_AA, 4)
    return out


def frame_correlation(row: dict, max_shift_m: float, half_width_m: float) -> np.ndarray | None:
    """[2S + 1, 2S + 1] standardised correlation of the crop's markings with the template, shifted by (i − S, j − S)
    pixels (rows, columns), S = ⌈max_shift_m / res⌉; None when the frame has too few template pixels."""
    gray = decode_jpeg(row, cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0
    res = float(row["sat_res_m_per_px"])
    lanes = [np.asarray(lane, np.float32) for lane in row["lane_points"]]
    inter = row.get("lane_is_intersection") or [False] * len(lanes)
    template = marking_template(lanes, inter, gray.shape, res, half_width_m)
    if template.sum() < MIN_TEMPLATE_PX:
        return None
    k = max(3, int(round(TOPHAT_M / res)) | 1)
    marks = cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    s = int(np.ceil(max_shift_m / res))
    padded = cv2.copyMakeBorder(marks, s, s, s, s, cv2.BORDER_REPLICATE)
    corr = cv2.matchTemplate(padded, template, cv2.TM_CCORR) / template.sum()
    return (corr - corr.mean()) / (corr.std() + 1e-9)


def read_at_city_offsets(corr: np.ndarray, row: dict, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
    """A frame's pixel-shift map ``corr`` [2S + 1, 2S + 1] (``frame_correlation``) read (bilinearly) at the ego shift
    R(−yaw)·o of every city offset o = (``east_m``, ``north_m``) (arrays of one shape, metres) → that shape."""
    res, s = float(row["sat_res_m_per_px"]), (corr.shape[0] - 1) // 2
    dx, dy = ego_shift_m(east_m, north_m, float(row["city_heading_rad"]))
    rows_px = (-dx / res + s).astype(np.float32)  # a shift of dx metres forward is −dx / res rows
    cols_px = (-dy / res + s).astype(np.float32)
    return cv2.remap(corr.astype(np.float32), cols_px, rows_px, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def estimate_offsets(
    rows: Iterable[dict],
    max_shift_m: float = 3.0,
    grid_step_m: float = 0.05,
    half_width_m: float = 1.7,
    max_offset_m: float = 2.5,
) -> dict[str, ImageryOffset]:
    """``rows`` (shard rows with ``COLUMNS``) → each city's offset (cities with fewer than ``MIN_FRAMES`` usable
    frames are left out). Offsets are searched within ±``max_offset_m`` east and north."""
    grid = np.arange(-max_offset_m, max_offset_m + 1e-9, grid_step_m)
    east, north = np.meshgrid(grid, grid, indexing="ij")
    sums: dict[str, np.ndarray] = {}
    counts: dict[str, int] = {}
    for row in rows:
        corr = frame_correlation(row, max_shift_m, half_width_m)
        if corr is None:
            continue
        city = row["city"]
        sums[city] = sums.get(city, 0.0) + read_at_city_offsets(corr, row, east, north)
        counts[city] = counts.get(city, 0) + 1
    out = {}
    for city, total in sums.items():
        if counts[city] < MIN_FRAMES:
            continue
        i, j = np.unravel_index(int(np.argmax(total)), total.shape)
        out[city] = ImageryOffset(city, float(grid[i]), float(grid[j]), counts[city])
    return out


def register_crop(img: np.ndarray, row: dict, offsets: dict[str, tuple[float, float]]) -> np.ndarray:
    """The crop ``img`` (full resolution, as decoded) resampled onto the HD map's frame when its city has an
    offset; else ``img`` itself."""
    o = offsets.get(row.get("city", ""))
    if o is None:
        return img
    try:
        res, yaw = float(row["sat_res_m_per_px"]), float(row["city_heading_rad"])
    except (KeyError, TypeError) as exc:
        raise DataError(f"frame {row.get('frame_id')}: imagery registration needs {exc} in the shard row") from None
    dx, dy = ego_shift_m(o[0], o[1], yaw)
    m = np.array([[1, 0, -dy / res], [0, 1, -dx / res]], np.float32)  # dst(r, c) = src(r − dx / res, c − dy / res)
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), flags=flags, borderMode=cv2.BORDER_REPLICATE)


def offsets_by_city(setting: Iterable[Sequence[Any]]) -> dict[str, tuple[float, float]]:
    """``[model] imagery_offsets_m`` ((city, east, north), …) → {city: (east, north)}."""
    return {str(c): (float(e), float(n)) for c, e, n in setting}


def split_rows(
    data_dir: str | Path,
    split: str | None,
    splits_file: str | Path | None = None,
    limit: int = REGISTRATION_FRAMES,
    frame_ids: set[str] | None = None,
) -> Iterator[dict]:
    """The first ``limit`` rows of ``split`` in file order, with ``COLUMNS`` (one row group read at a time)."""
    import pyarrow.parquet as pq

    from .shard_index import RowGroupIndex

    index = RowGroupIndex.build(data_dir, split, splits_file, frame_ids)
    n = 0
    for g in index.groups:
        try:
            table = pq.ParquetFile(g.shard).read_row_group(g.group, columns=COLUMNS)
        except (OSError, ValueError) as exc:
            raise DataError(f"{g.shard}: row group {g.group} cannot be read for imagery registration ({exc})") from None
        rows = table.to_pylist()
        for r in g.rows:
            if n >= limit:
                return
            yield rows[r]
            n += 1


def registered_config(
    mcfg: ModelConfig,
    data_dir: str | Path,
    split: str | None,
    splits_file: str | Path | None = None,
    frame_ids: set[str] | None = None,
    limit: int = REGISTRATION_FRAMES,
) -> tuple[ModelConfig, dict[str, ImageryOffset]]:
    """``mcfg`` with ``imagery_offsets_m`` estimated on ``split`` when ``register_imagery`` asks for it and no
    offsets are set yet; else ``mcfg`` itself. Returns (config, {city: ImageryOffset} estimated)."""
    from dataclasses import replace

    if not mcfg.register_imagery or mcfg.imagery_offsets_m or mcfg.modality == "sd":
        return mcfg, {}
    found = estimate_offsets(split_rows(data_dir, split, splits_file, limit, frame_ids))
    if not found:  # the recipe asks for it by default: a small dataset trains on, uncorrected, and says so
        print(
            f"imagery registration: fewer than {MIN_FRAMES} frames with lanes outside intersections in the first "
            f"{limit} frames of split {split!r} of {data_dir}; crops are not corrected (set [model] "
            "imagery_offsets_m by hand, or register_imagery = false to silence this)",
            file=sys.stderr,
        )
        return mcfg, {}
    return replace(mcfg, imagery_offsets_m=tuple(o.as_setting() for o in found.values())), found
