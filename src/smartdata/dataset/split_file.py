"""Which frames a split holds: reading a splits file (``smart dataset split`` writes it; default
``<dataset>/splits.json``, a JSON object of split name → frame ids; local or on an object store)."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ConfigError, InputFileError
from ..storage.location import as_location
from ..storage.object_path import ObjectPath


def split_ids(
    dataset_dir: str | Path | ObjectPath, split: str | None, splits_file: str | Path | ObjectPath | None = None
) -> set[str] | None:
    """The frame ids of ``split`` (None: every frame, returned as None)."""
    if split is None:
        return None
    path = as_location(splits_file, "--splits") if splits_file else as_location(dataset_dir) / "splits.json"
    if not path.is_file():
        raise InputFileError(
            path,
            f"no splits file; run `smart dataset split {dataset_dir} --geo-disjoint --out {path}` or pass --splits",
        )
    try:
        splits = json.loads(path.read_text())
        if not isinstance(splits, dict):
            raise ValueError("expected a JSON object of split name → frame ids")
    except ValueError as exc:
        raise InputFileError(path, f"not a splits file ({exc})") from None
    if split not in splits:
        raise ConfigError(f"{path} has no split {split!r} (it has {sorted(splits)})")
    return set(splits[split])
