"""The inputs of a build: AV2 scenarios / sensor logs (``av2/inputs.py``) and geo-referenced HD-map files.

* A root that is a file: an AV2 file (``scenario_*.parquet``, ``log_map_archive_*.json``,
  ``city_SE3_egovehicle.feather``) stands for its folder, as before; any other file is an HD-map input.
* A root that is a folder: every AV2 input under it, and every file with an HD-map suffix (``.osm``, ``.xodr``,
  ``.bin``, ``.geojson``) outside the AV2 input folders (whose ``.osm`` files are SD extracts).
* An HD map's format is detected from its content when it is read (``hdmap/detect.py``), never from its name:
  a file that is not a map is skipped with its reason, like any malformed map.
* :func:`input_key`: an input's identity in the task plan, the skipped list and the manifest (the folder of an
  AV2 input, the file of an HD map).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..av2.inputs import POSE_FILE, AV2Input, discover_inputs, input_at
from ..av2.object_inputs import discover_object_inputs
from ..errors import InputFileError
from ..storage.object_path import ObjectPath
from ..storage.uri import is_uri

HDMAP = "hdmap"
HDMAP_SUFFIXES = (".osm", ".xodr", ".bin", ".geojson")


@dataclass(frozen=True)
class HDMapInput:
    """One HD-map file (Lanelet2, OpenDRIVE, Apollo, lane-graph GeoJSON): frames are synthesised along its lanes."""

    path: Path
    kind: str = HDMAP

    @property
    def input_id(self) -> str:
        return self.path.name


BuildInput = AV2Input | HDMapInput


def input_key(item: BuildInput) -> str:
    return str(item.path) if isinstance(item, HDMapInput) else str(item.folder)


def is_av2_file(p: Path) -> bool:
    n = p.name
    return (
        (n.startswith("scenario_") and n.endswith(".parquet"))
        or n == POSE_FILE
        or (n.startswith("log_map_archive_") and n.endswith(".json"))
    )


def _hd_map_files(root: Path) -> list[Path]:
    """Files with an HD-map suffix under ``root``, outside AV2 input folders, sorted."""
    out: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        here = Path(dirpath)
        try:
            is_input = input_at(here) is not None
        except InputFileError:
            is_input = True  # a broken AV2 folder: reported by the AV2 walk
        if is_input:
            dirnames.clear()
            continue
        out.extend(here / f for f in sorted(filenames) if not f.startswith(".") and f.lower().endswith(HDMAP_SUFFIXES))
    return out


def discover_build_inputs(
    root: str | Path, errors: list[tuple[Path | ObjectPath, str]] | None = None
) -> list[BuildInput]:
    """Every AV2 input and HD-map file at or under ``root`` (an object-store root: AV2 inputs, ``object_inputs.py``).

    A broken AV2 input folder raises, unless ``errors`` is given (then it is appended there as (folder, message)).
    """
    if is_uri(root):
        found: list[tuple[str, str]] = []
        remote = list(discover_object_inputs(ObjectPath.parse(str(root), "[inputs] roots"), found))
        if found and errors is None:
            raise InputFileError(found[0][0], found[0][1].split(": ", 1)[-1])
        if errors is not None:
            errors.extend((ObjectPath.parse(folder), message) for folder, message in found)
        if not remote and not found:
            raise InputFileError(
                root, "no AV2 scenario (<id>/scenario_<id>.parquet) or sensor log found under this URI"
            )
        return list(remote)
    p = Path(root)
    if not p.exists():
        raise InputFileError(p, "input not found (an AV2 folder, a folder of HD maps or an HD-map file)")
    local_errors: list[tuple[Path, str]] | None = None if errors is None else []
    if p.is_file():
        items: list[BuildInput] = list(discover_inputs(p, local_errors)) if is_av2_file(p) else [HDMapInput(p)]
        if errors is not None and local_errors:
            errors.extend(local_errors)
        return items
    maps = [HDMapInput(f) for f in _hd_map_files(p)]
    if not maps:
        items = list(discover_inputs(p, local_errors))
        if errors is not None and local_errors:
            errors.extend(local_errors)
        return items
    av2_errors: list[tuple[Path, str]] = []
    try:
        av2 = discover_inputs(p, av2_errors)
    except InputFileError:  # no AV2 input under the root: it holds HD maps only
        av2 = []
    if av2_errors and errors is None:
        folder, message = av2_errors[0]
        raise InputFileError(folder, message.split(": ", 1)[-1])
    if errors is not None:
        errors.extend(av2_errors)
    return [*av2, *maps]
