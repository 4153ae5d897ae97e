"""AV2 inputs under an object-store root (``s3://argoverse/datasets/av2/motion-forecasting/train``), listed lazily.

The driver lists one level at a time and never looks inside a scenario folder: a folder named like an AV2
scenario id (a UUID) is a motion-forecasting scenario whose two objects follow from its name,
``<id>/scenario_<id>.parquet`` and ``<id>/log_map_archive_<id>.json``; the worker that plans or builds it reads
them itself (a missing one skips the input with its reason). For the public train split that is one listing of
≈ 200k folder names (≈ 200 pages of 1,000), not of its 400k keys nor 200k requests, and inputs are yielded as
each listed level is read. Other folders (``train/``, ``val/``) are listed in turn; a root that is itself a
scenario folder or a sensor log (``city_SE3_egovehicle.feather`` + ``map/``) is read from its listing.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

from ..errors import InputFileError
from ..storage.object_path import ObjectPath
from .inputs import POSE_FILE, SCENARIO, SENSOR_LOG, AV2Input

SCENARIO_ID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")
MAX_DEPTH = 4  # root → split → scenario folders, with room for one more level


def scenario_input(folder: ObjectPath) -> AV2Input:
    """The motion-forecasting scenario stored in ``folder`` by the AV2 naming convention (nothing is read)."""
    sid = folder.name
    return AV2Input(SCENARIO, folder, folder / f"scenario_{sid}.parquet", folder / f"log_map_archive_{sid}.json")


def _input_in_listing(folder: ObjectPath, names: list[str]) -> AV2Input | None:
    scenarios = sorted(n for n in names if n.startswith("scenario_") and n.endswith(".parquet"))
    maps = sorted(n for n in names if n.startswith("log_map_archive_") and n.endswith(".json"))
    if scenarios:
        if len(scenarios) > 1 or len(maps) != 1:
            what = f"{len(scenarios)} scenario parquet files" if len(scenarios) > 1 else f"{len(maps)} map files"
            raise InputFileError(folder, f"{what}; expected one scenario_*.parquet and one log_map_archive_*.json")
        return AV2Input(SCENARIO, folder, folder / scenarios[0], folder / maps[0])
    if POSE_FILE in names:
        map_names = sorted(p.name for p in (folder / "map").iterdir() if p.name.startswith("log_map_archive_"))
        if len(map_names) != 1:
            raise InputFileError(folder, f"sensor log has {len(map_names)} map/log_map_archive_*.json; expected one")
        return AV2Input(SENSOR_LOG, folder, folder / POSE_FILE, folder / "map" / map_names[0])
    return None


def discover_object_inputs(
    root: ObjectPath, errors: list[tuple[str, str]] | None = None, depth: int = 0
) -> Iterator[AV2Input]:
    """Every AV2 input at or under ``root``, in key order. A broken input folder raises, unless ``errors`` is given
    (then it is appended there as (folder, message) and the listing goes on)."""
    if root.name.endswith(".parquet") or root.name.endswith(".json") or root.name == POSE_FILE:
        root = root.parent  # a file of an input stands for its folder, as on disk
    entries = root.entries()
    try:
        item = _input_in_listing(root, [p.name for p, is_dir in entries if not is_dir])
    except InputFileError as exc:
        if errors is None:
            raise
        errors.append((str(root), str(exc)))
        return
    if item is not None:
        yield item
        return
    for path, is_dir in entries:
        if not is_dir or path.name.startswith("."):
            continue
        if SCENARIO_ID.match(path.name):
            yield scenario_input(path)
        elif depth < MAX_DEPTH:
            yield from discover_object_inputs(path, errors, depth + 1)
