"""Geo-referenced frames sampled from AV2 scenarios and sensor logs.

A frame is one ego pose: where it is in the city frame and in WGS84, and where it points (city heading
and ENU heading, which differ by the grid convergence). Sampling keeps one pose every ``1 / rate_hz``
seconds (forecasting: every ``round(10 / rate_hz)`` steps, so 2 Hz gives timesteps 0, 5, …, 105;
sensor logs: the pose nearest to each multiple of the period after the first pose) and, optionally,
drops still frames: a frame is kept only when the ego moved at least ``drop_still_m`` since the last kept one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, InputFileError
from ..geo.cities import city_from_any
from ..geo.georef import CityGeoref
from ..geometry.se3 import SE3, quat_wxyz_to_rotation
from .hd_map import HDMap
from .inputs import SCENARIO, AV2Input
from .scenario import Scenario
from .sensor_log import PoseLog

FORECASTING_RATE_HZ = 10.0


@dataclass(frozen=True)
class SamplingConfig:
    rate_hz: float = 2.0
    drop_still_m: float = 0.0  # 0 = keep still frames

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0):
            raise ConfigError(f"rate_hz must be > 0, got {self.rate_hz}")
        if self.drop_still_m < 0:
            raise ConfigError(f"drop_still_m must be >= 0, got {self.drop_still_m}")


@dataclass(frozen=True)
class Frame:
    frame_id: str  # <scenario_id>_<timestep:03d> or <log_id>_<timestamp_ns>
    scenario_id: str  # scenario id, or log id for sensor logs
    city: str  # ATX, DTW, MIA, PAO, PIT, WDC (SIM for simulated worlds)
    kind: str  # "scenario" or "sensor_log"
    timestep: int | None
    timestamp_ns: int
    city_x_m: float
    city_y_m: float
    city_z_m: float  # sensor logs: pose z; forecasting: HD-map ground height under the ego
    city_heading_rad: float
    lat_deg: float
    lon_deg: float
    heading_enu_rad: float
    quat_wxyz: tuple[float, float, float, float] | None = None  # sensor logs: the full ego attitude

    def city_SE3_ego(self) -> SE3:
        """Ego → city transform: the full attitude for sensor logs, yaw only (flat) for forecasting."""
        if self.quat_wxyz is not None:
            rot = quat_wxyz_to_rotation(*self.quat_wxyz)
        else:
            c, s = np.cos(self.city_heading_rad), np.sin(self.city_heading_rad)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return SE3(rot, np.array([self.city_x_m, self.city_y_m, self.city_z_m]))

    def to_json(self) -> dict:
        d = asdict(self)
        if d["quat_wxyz"] is not None:
            d["quat_wxyz"] = list(d["quat_wxyz"])
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Frame":
        fields: dict[str, Any] = {k: d.get(k) for k in cls.__dataclass_fields__}
        fields["quat_wxyz"] = tuple(fields["quat_wxyz"]) if fields.get("quat_wxyz") else None
        fields.setdefault("kind", SCENARIO)
        if fields["kind"] is None:
            fields["kind"] = SCENARIO
        if fields.get("city_z_m") is None:
            fields["city_z_m"] = 0.0
        return cls(**fields)


def _keep_moving(xy: np.ndarray, drop_still_m: float) -> list[int]:
    if drop_still_m <= 0:
        return list(range(len(xy)))
    kept = [0]
    for i in range(1, len(xy)):
        if np.hypot(*(xy[i] - xy[kept[-1]])) >= drop_still_m:
            kept.append(i)
    return kept


def city_code_of(item: AV2Input, scenario: Scenario | None, hd_map: HDMap) -> str:
    if scenario is not None:
        return city_from_any(scenario.city_name).code
    if hd_map.city_code_in_name is None:
        raise InputFileError(hd_map.path, "cannot tell the city: the map name has no ____<CITY>_city_ part")
    return city_from_any(hd_map.city_code_in_name).code


def sample_frames(item: AV2Input, sampling: SamplingConfig, hd_map: HDMap | None = None) -> list[Frame]:
    """The sampled frames of one scenario or sensor log."""
    hd_map = hd_map or HDMap.from_json_file(item.map_path)
    if item.kind == SCENARIO:
        return _scenario_frames(Scenario.from_parquet(item.data_path), hd_map, sampling)
    return _log_frames(item, PoseLog.from_feather(item.data_path), hd_map, sampling)


def _scenario_frames(sc: Scenario, hd_map: HDMap, sampling: SamplingConfig) -> list[Frame]:
    try:
        if sc.city_name.upper() == "SIM":
            from ..geo.sim_world import ensure_sim_city

            ensure_sim_city(sc.path)
        city = city_from_any(sc.city_name).code
    except Exception as exc:
        raise InputFileError(sc.path, str(exc)) from None
    geo = CityGeoref.for_city(city)
    step = max(1, int(round(FORECASTING_RATE_HZ / sampling.rate_hz)))
    ego = sc.ego
    sel = np.nonzero(ego.timesteps % step == 0)[0]
    kept = sel[_keep_moving(ego.position_m[sel], sampling.drop_still_m)]
    frames = []
    for i in kept:
        ts = int(ego.timesteps[i])
        x, y = ego.position_m[i]
        lat_a, lon_a = geo.city_to_wgs84(x, y)
        lat, lon = float(lat_a), float(lon_a)
        heading = float(ego.heading_rad[i])
        frames.append(
            Frame(
                frame_id=f"{sc.scenario_id}_{ts:03d}",
                scenario_id=sc.scenario_id,
                city=city,
                kind=SCENARIO,
                timestep=ts,
                timestamp_ns=int(sc.timestamps_ns[ts])
                if ts < len(sc.timestamps_ns)
                else int(sc.timestamps_ns[0] + ts * 100_000_000),
                city_x_m=float(x),
                city_y_m=float(y),
                city_z_m=hd_map.ground_height_m(float(x), float(y)),
                city_heading_rad=heading,
                lat_deg=lat,
                lon_deg=lon,
                heading_enu_rad=geo.city_heading_to_enu(heading, lat, lon),
            )
        )
    return frames


def _log_frames(item: AV2Input, poses: PoseLog, hd_map: HDMap, sampling: SamplingConfig) -> list[Frame]:
    city = city_code_of(item, None, hd_map)
    geo = CityGeoref.for_city(city)
    t = poses.timestamps_ns
    period_ns = int(round(1e9 / sampling.rate_hz))
    targets = np.arange(t[0], t[-1] + 1, period_ns, dtype=np.int64)
    idx = np.clip(np.searchsorted(t, targets), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[prev] - targets) <= np.abs(t[idx] - targets), prev, idx)
    idx = np.unique(idx)
    idx = idx[_keep_moving(poses.translation_m[idx, :2], sampling.drop_still_m)]
    yaw = poses.yaw_rad()
    frames = []
    for i in idx:
        x, y, z = poses.translation_m[i]
        qw, qx, qy, qz = poses.quat_wxyz[i]
        lat_a, lon_a = geo.city_to_wgs84(x, y)
        lat, lon = float(lat_a), float(lon_a)
        frames.append(
            Frame(
                frame_id=f"{item.input_id}_{int(t[i])}",
                scenario_id=item.input_id,
                city=city,
                kind=item.kind,
                timestep=None,
                timestamp_ns=int(t[i]),
                city_x_m=float(x),
                city_y_m=float(y),
                city_z_m=float(z),
                city_heading_rad=float(yaw[i]),
                lat_deg=lat,
                lon_deg=lon,
                heading_enu_rad=geo.city_heading_to_enu(float(yaw[i]), lat, lon),
                quat_wxyz=(float(qw), float(qx), float(qy), float(qz)),
            )
        )
    return frames


def load_frames_json(path: str | Path) -> list[Frame]:
    """Frames from the output of ``smart av2 frames --json``."""
    import json

    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "frames file not found")
    try:
        data = json.loads(p.read_text())
        if not isinstance(data, list):
            raise ValueError("expected a JSON list of frames")
        frames = [Frame.from_json(d) for d in data]
    except (ValueError, TypeError, KeyError) as exc:
        raise InputFileError(p, f"not a frames list from `smart av2 frames --json` ({exc})") from None
    from ..geo.coordinates import check_pose

    for f in frames:
        check_pose(f.lat_deg, f.lon_deg, f.heading_enu_rad, f"{p}: frame {f.frame_id}")
    return frames


def frame_at(item: AV2Input, hd_map: HDMap, timestep: int | None = None, timestamp_ns: int | None = None) -> Frame:
    """The frame of one scenario timestep, or of the sensor-log pose nearest to ``timestamp_ns`` (≤ 50 ms)."""
    if item.kind == SCENARIO:
        if timestep is None:
            raise ConfigError("a forecasting scenario needs --timestep (0–109)")
        frames = [
            f
            for f in _scenario_frames(Scenario.from_parquet(item.data_path), hd_map, SamplingConfig(10.0))
            if f.timestep == timestep
        ]
        if not frames:
            raise ConfigError(f"timestep {timestep} is not in {item.data_path} (the ego track has no pose there)")
        return frames[0]
    if timestamp_ns is None:
        raise ConfigError("a sensor log needs --timestamp-ns")
    poses = PoseLog.from_feather(item.data_path)
    i = int(np.argmin(np.abs(poses.timestamps_ns - timestamp_ns)))
    if abs(int(poses.timestamps_ns[i]) - timestamp_ns) > 50_000_000:
        raise ConfigError(
            f"no pose within 50 ms of timestamp {timestamp_ns} in {item.data_path} "
            f"(poses span {poses.timestamps_ns[0]}–{poses.timestamps_ns[-1]})"
        )
    sub = PoseLog(
        poses.path, poses.timestamps_ns[i : i + 1], poses.quat_wxyz[i : i + 1], poses.translation_m[i : i + 1]
    )
    return _log_frames(item, sub, hd_map, SamplingConfig(1.0))[0]
