"""An AV2 motion-forecasting scenario (``scenario_<id>.parquet``): tracks at 10 Hz, the ego is track ``AV``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputFileError
from ..storage.location import as_location
from ..storage.object_path import ObjectPath

EGO_TRACK_ID = "AV"
_REQUIRED = (
    "track_id",
    "timestep",
    "position_x",
    "position_y",
    "heading",
    "scenario_id",
    "start_timestamp",
    "end_timestamp",
    "num_timestamps",
    "city",
)


@dataclass(frozen=True)
class Track:
    track_id: str
    object_type: str
    timesteps: np.ndarray  # [T] int64
    position_m: np.ndarray  # [T, 2] city frame
    heading_rad: np.ndarray  # [T] city frame
    velocity_m_per_s: np.ndarray  # [T, 2]


@dataclass(frozen=True)
class Scenario:
    path: str
    scenario_id: str
    city_name: str  # as in the file: "austin", …
    focal_track_id: str
    timestamps_ns: np.ndarray  # [num_timestamps] int64, evenly spaced from start to end
    tracks: dict[str, Track]

    @property
    def ego(self) -> Track:
        return self.tracks[EGO_TRACK_ID]

    @classmethod
    def from_parquet(cls, path: str | Path | ObjectPath) -> "Scenario":
        path = as_location(path)
        if not path.is_file():
            raise InputFileError(path, "scenario file not found")
        try:
            table = pq.read_table(path if isinstance(path, Path) else path.open_input())
        except (OSError, pa.ArrowException) as exc:
            raise InputFileError(path, f"malformed parquet ({exc})") from None
        missing = [c for c in _REQUIRED if c not in table.column_names]
        if missing:
            raise InputFileError(path, f"not an AV2 scenario: missing columns {missing}")
        if table.num_rows == 0:
            raise InputFileError(path, "scenario has no rows")
        cols = {c: table.column(c).to_numpy(zero_copy_only=False) for c in table.column_names}
        first = {c: cols[c][0] for c in ("scenario_id", "start_timestamp", "end_timestamp", "num_timestamps", "city")}
        num = int(first["num_timestamps"])
        timestamps_ns = (
            np.linspace(int(first["start_timestamp"]), int(first["end_timestamp"]), num).round().astype(np.int64)
        )
        track_ids = cols["track_id"].astype(str)
        order = np.lexsort((cols["timestep"], track_ids))
        tracks: dict[str, Track] = {}
        uniq, starts = np.unique(track_ids[order], return_index=True)
        bounds = list(starts) + [len(order)]
        vx = cols.get("velocity_x", np.zeros(len(order)))
        vy = cols.get("velocity_y", np.zeros(len(order)))
        otype = cols.get("object_type", np.array(["unknown"] * len(order), dtype=object))
        for i, tid in enumerate(uniq):
            idx = order[bounds[i] : bounds[i + 1]]
            tracks[str(tid)] = Track(
                track_id=str(tid),
                object_type=str(otype[idx[0]]),
                timesteps=cols["timestep"][idx].astype(np.int64),
                position_m=np.stack([cols["position_x"][idx], cols["position_y"][idx]], axis=1).astype(np.float64),
                heading_rad=cols["heading"][idx].astype(np.float64),
                velocity_m_per_s=np.stack([vx[idx], vy[idx]], axis=1).astype(np.float64),
            )
        if EGO_TRACK_ID not in tracks or len(tracks[EGO_TRACK_ID].timesteps) == 0:
            raise InputFileError(path, f"scenario has no ego track (track_id == {EGO_TRACK_ID!r})")
        ego = tracks[EGO_TRACK_ID]
        if not (np.all(np.isfinite(ego.position_m)) and np.all(np.isfinite(ego.heading_rad))):
            raise InputFileError(path, "ego track has non-finite positions or headings")
        focal = str(cols["focal_track_id"][0]) if "focal_track_id" in cols else ""
        return cls(str(path), str(first["scenario_id"]), str(first["city"]), focal, timestamps_ns, tracks)
