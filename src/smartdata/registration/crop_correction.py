"""A stored crop moved onto its HD map's frame: the correction every reader applies (training, calibration,
predict, priors export, ``smart dataset show``).

A crop whose area has a correction c (city frame, ``registration_file``) is resampled so that the pixel at ego point
p shows what the stored crop shows at p + R(−yaw)·c (edges replicated over the ≤ 2 m strip that has no pixels).
Areas are (city, sat_source); ``by_city`` holds the offsets of checkpoints of earlier versions (``[model]
imagery_offsets_m``), applied by city alone. Crops of other areas are returned as they are (the same array).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..errors import RegistrationError
from .marking_correlation import ego_shift_m

if TYPE_CHECKING:
    from ..storage.object_path import ObjectPath


@dataclass(frozen=True)
class CropCorrection:
    by_area: dict[tuple[str, str], tuple[float, float]] = field(default_factory=dict)  # (city, sat_source) → (e, n)
    by_city: dict[str, tuple[float, float]] = field(default_factory=dict)  # checkpoints of earlier versions
    origin: str = ""  # where the offsets come from, for messages

    def __bool__(self) -> bool:
        return bool(self.by_area or self.by_city)

    def offset_for(self, row: dict) -> tuple[float, float] | None:
        city = str(row.get("city", ""))
        got = self.by_area.get((city, str(row.get("sat_source", ""))))
        return got if got is not None else self.by_city.get(city)

    def apply(self, img: np.ndarray, row: dict) -> np.ndarray:
        """``img`` (the row's crop at full resolution, as decoded) corrected, or ``img`` itself."""
        o = self.offset_for(row)
        return img if o is None else shift_crop(img, row, o)


def shift_crop(img: np.ndarray, row: dict, offset_m: tuple[float, float]) -> np.ndarray:
    """``img`` resampled so that the pixel at ego p shows what it shows at p + R(−yaw)·offset (bilinear)."""
    try:
        res, yaw = float(row["sat_res_m_per_px"]), float(row["city_heading_rad"])
    except (KeyError, TypeError) as exc:
        raise RegistrationError(
            f"frame {row.get('frame_id')}: imagery registration needs {exc} in the shard row"
        ) from None
    dx, dy = ego_shift_m(offset_m[0], offset_m[1], yaw)
    m = np.array([[1, 0, -dy / res], [0, 1, -dx / res]], np.float32)  # dst(r, c) = src(r − dx / res, c − dy / res)
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), flags=flags, borderMode=cv2.BORDER_REPLICATE)


def corrected_row(row: dict, correction: CropCorrection, jpeg_quality: int = 95) -> dict:
    """``row`` with its ``sat_jpeg`` corrected (decoded, shifted, encoded again), or ``row`` itself."""
    o = correction.offset_for(row)
    if o is None or not row.get("sat_jpeg"):
        return row
    img = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise RegistrationError(f"frame {row.get('frame_id')}: sat_jpeg is empty or does not decode as a JPEG")
    ok, buf = cv2.imencode(".jpg", shift_crop(img, row, o), [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    if not ok:
        raise RegistrationError(f"frame {row.get('frame_id')}: the corrected crop could not be encoded")
    return {**row, "sat_jpeg": buf.tobytes()}


def dataset_correction(data_dir: str | Path | ObjectPath) -> CropCorrection:
    """The correction a reader of ``data_dir`` applies: its ``registration.json`` (empty when it has none)."""
    from .registration_file import REGISTRATION_FILE, read_registration

    reg = read_registration(data_dir)
    if reg is None:
        return CropCorrection()
    return CropCorrection(by_area=reg.corrections(), origin=f"{data_dir}/{REGISTRATION_FILE}")
