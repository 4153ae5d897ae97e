"""Finding AV2 inputs: a scenario folder, a sensor-log folder, or a root holding many of either.

* forecasting scenario: ``<id>/scenario_<id>.parquet`` + ``<id>/log_map_archive_<id>.json``
* sensor log: ``<log>/city_SE3_egovehicle.feather`` + ``<log>/map/log_map_archive_*.json``
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputFileError
from ..storage.location import Location

SCENARIO = "scenario"
SENSOR_LOG = "sensor_log"
POSE_FILE = "city_SE3_egovehicle.feather"


@dataclass(frozen=True)
class AV2Input:
    """One scenario or sensor log, on disk or in an object store (``object_inputs.py``)."""

    kind: str  # SCENARIO or SENSOR_LOG
    folder: Location
    data_path: Location  # the scenario parquet or the pose feather
    map_path: Location

    @property
    def input_id(self) -> str:
        """Scenario id or log id (the folder name)."""
        return self.folder.name


def _map_in(folder: Path) -> Path:
    maps = sorted(folder.glob("log_map_archive_*.json"))
    if not maps:
        raise InputFileError(folder, "no log_map_archive_*.json map in this folder")
    if len(maps) > 1:
        raise InputFileError(folder, f"{len(maps)} map files; expected one log_map_archive_*.json")
    return maps[0]


def input_at(folder: Path) -> AV2Input | None:
    """The input stored directly in ``folder``, or None when the folder holds neither layout."""
    scenarios = sorted(folder.glob("scenario_*.parquet"))
    if scenarios:
        if len(scenarios) > 1:
            raise InputFileError(folder, f"{len(scenarios)} scenario parquet files; expected one")
        return AV2Input(SCENARIO, folder, scenarios[0], _map_in(folder))
    if (folder / POSE_FILE).is_file():
        map_dir = folder / "map"
        if not map_dir.is_dir():
            raise InputFileError(folder, "sensor log has no map/ folder with log_map_archive_*.json")
        return AV2Input(SENSOR_LOG, folder, folder / POSE_FILE, _map_in(map_dir))
    return None


def discover_inputs(path: str | Path, errors: list[tuple[Path, str]] | None = None) -> list[AV2Input]:
    """Every scenario and sensor log at or under ``path``, sorted by folder path.

    A broken input folder (no map, two scenario files) raises, unless ``errors`` is given: then it is
    appended there as (folder, message) and the walk goes on.
    """
    root = Path(path)
    if not root.exists():
        raise InputFileError(root, "folder not found")
    if root.is_file():
        root = root.parent
    out: list[AV2Input] = []
    for dirpath, dirnames, _ in os.walk(root):  # the root itself first
        dirnames.sort()
        here = Path(dirpath)
        try:
            item = input_at(here)
        except InputFileError as exc:
            if errors is None:
                raise
            errors.append((here, str(exc)))
            item = None
            dirnames.clear()
        if item is not None:
            out.append(item)
            dirnames.clear()  # a scenario or log folder holds no further inputs
    if not out and not errors:
        raise InputFileError(
            root, "no AV2 scenario (scenario_*.parquet) or sensor log (city_SE3_egovehicle.feather) found"
        )
    return out
