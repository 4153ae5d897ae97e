"""AV2 sensor-log ego poses (``city_SE3_egovehicle.feather``): scalar-first quaternions, ego → city."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.feather as feather

from ..errors import InputFileError
from ..geometry.se3 import SE3, quat_wxyz_to_rotation
from ..storage.location import as_location
from ..storage.object_path import ObjectPath

_COLUMNS = ("timestamp_ns", "qw", "qx", "qy", "qz", "tx_m", "ty_m", "tz_m")


@dataclass(frozen=True)
class PoseLog:
    """Ego poses of one sensor log, sorted by time. ``city_SE3_ego(i)`` maps ego points to the city frame."""

    path: str
    timestamps_ns: np.ndarray  # [T] int64
    quat_wxyz: np.ndarray  # [T, 4]
    translation_m: np.ndarray  # [T, 3]

    def __post_init__(self) -> None:
        t = len(self.timestamps_ns)
        if self.quat_wxyz.shape != (t, 4) or self.translation_m.shape != (t, 3):
            raise ValueError("PoseLog arrays must be [T], [T, 4], [T, 3]")

    @classmethod
    def from_feather(cls, path: str | Path | ObjectPath) -> "PoseLog":
        path = as_location(path)
        if not path.is_file():
            raise InputFileError(path, "pose file not found")
        try:
            table = feather.read_table(path if isinstance(path, Path) else io.BytesIO(path.read_bytes()))
        except (OSError, pa.ArrowException) as exc:
            raise InputFileError(path, f"malformed feather file ({exc})") from None
        missing = [c for c in _COLUMNS if c not in table.column_names]
        if missing:
            raise InputFileError(path, f"not an AV2 pose file: missing columns {missing}")
        if table.num_rows == 0:
            raise InputFileError(path, "pose file has no rows (empty ego track)")
        a = {c: table.column(c).to_numpy() for c in _COLUMNS}
        order = np.argsort(a["timestamp_ns"], kind="stable")
        quat = np.stack([a["qw"], a["qx"], a["qy"], a["qz"]], axis=1)[order].astype(np.float64)
        trans = np.stack([a["tx_m"], a["ty_m"], a["tz_m"]], axis=1)[order].astype(np.float64)
        if not (np.all(np.isfinite(quat)) and np.all(np.isfinite(trans))):
            raise InputFileError(path, "pose file has non-finite values")
        return cls(str(path), a["timestamp_ns"][order].astype(np.int64), quat, trans)

    def city_SE3_ego(self, index: int) -> SE3:
        return SE3(quat_wxyz_to_rotation(*self.quat_wxyz[index]), self.translation_m[index].copy())

    def yaw_rad(self) -> np.ndarray:
        """City-frame heading of the ego x axis for every pose, ``[T]``."""
        w, x, y, z = self.quat_wxyz.T
        return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
