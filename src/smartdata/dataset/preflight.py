"""Checks that stop a build before its first task, each with one error naming the file and the setting to fix.

* every ``[inputs] roots`` entry exists and can be read (a missing root is a typo, not a skipped input; an
  object-store root is listed once, so that credentials and endpoints are checked too);
* the OSM files the SD settings name (``[sd] source`` as a file or folder, every ``[sd.sources]`` entry) exist,
  can be read and have an OSM header (a text file, an HTML page or a truncated download is caught here, not after
  planning);
* the roots hold at least one input (``no_inputs``, after discovery).

The tile source is checked by the prefetch itself (``tiles/http_fetcher.py``: a source that answers only errors
to its first requests stops it); the output folder by its lock (``folder_lock.py``) and ``make_temp``.
"""

from __future__ import annotations

import os
from pathlib import Path

import osmium

from ..errors import ConfigError, InputFileError
from ..sd.osm_file import is_osm_file
from ..storage.object_path import ObjectPath
from ..storage.uri import is_uri
from .pipeline_config import DERIVED, PER_INPUT, PipelineConfig


def check_before_work(cfg: PipelineConfig) -> None:
    where = cfg.source_file or "the pipeline"
    for root in cfg.roots:
        if is_uri(root):  # one listing request: a typo, missing credentials or a wrong endpoint stop here
            if not ObjectPath.parse(root, f"[inputs] roots in {where}").is_dir():
                raise InputFileError(
                    root, f"input root not found (no object under this prefix); fix [inputs] roots in {where}"
                )
            continue
        p = Path(root)
        if not p.exists():
            raise InputFileError(p, f"input root not found; fix [inputs] roots in {where}")
        if not os.access(p, os.R_OK | (os.X_OK if p.is_dir() else 0)):
            raise InputFileError(p, f"cannot read this input root (permission denied); fix [inputs] roots in {where}")
    for path, setting in _osm_files(cfg):
        check_osm_file(path, f"{setting} in {where}")


def _osm_files(cfg: PipelineConfig) -> list[tuple[Path, str]]:
    src = cfg.sd.source
    table = cfg.sd.source_by_city()
    if table:
        return [(Path(f), f"[sd.sources] {city}") for city, f in sorted(table.items())]
    if src in (PER_INPUT, DERIVED) or src.startswith("overpass"):
        return []
    p = Path(src)
    if not p.exists():
        raise InputFileError(p, f"SD source not found; fix [sd] source in {cfg.source_file or 'the pipeline'}")
    if p.is_dir():
        return [(f, "[sd] source") for f in sorted(p.iterdir()) if f.is_file() and is_osm_file(f)]
    return [(p, "[sd] source")]


def check_osm_file(path: Path, setting: str) -> None:
    """The file exists, can be read and opens as OSM (header only: cheap even for a state extract)."""
    if not path.is_file():
        raise InputFileError(path, f"OSM file not found; fix {setting}")
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except PermissionError:
        raise InputFileError(path, f"cannot read this OSM file (permission denied); fix {setting}") from None
    if not head:
        raise InputFileError(path, f"the OSM file is empty; fix {setting}")
    try:
        reader = osmium.io.Reader(str(path), osmium.osm.osm_entity_bits.NOTHING)
        reader.header()
        reader.close()
    except RuntimeError as exc:
        raise InputFileError(path, f"not a readable OSM file ({str(exc)[:120]}); fix {setting}") from None


def check_found_inputs(cfg: PipelineConfig, n_inputs: int, root_errors: list[dict]) -> None:
    if n_inputs:
        return
    why = f": {root_errors[0]['reason']}" if root_errors else ""
    raise ConfigError(
        f"no inputs (AV2 scenarios or sensor logs, HD maps) under [inputs] roots of {cfg.source_file or 'the pipeline'}"
        f"{why}"
    )
