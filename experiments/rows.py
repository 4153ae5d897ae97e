"""One experiment row: a small TOML file ``experiments/rows/<name>.toml``.

    name = "sat_prop"                  # the file's name
    modality = "sat"                   # sd | sat | both
    description = "one line: what the row switches and why"
    [model]                            # ModelConfig overrides, applied after the recipe (MODALITY_RECIPE); optional
    trace_axis = false
    [train]                            # [train] settings of the pipeline; optional
    [predict]                          # [predict] settings; optional

A row's pipeline is pipelines/train_small.toml with the row's tables merged in (``pipeline_text``). The runner's
``--seed`` and ``--minutes`` set ``[train] seed`` and ``max_minutes``, so a row may not; ``{seed}`` in its
``[train] init_weights`` becomes the run's seed (each seed fine-tunes the start of the same seed). Every key is checked
against ModelConfig, TrainConfig and PredictConfig, and every value by smartmodel's own pipeline loader: a row
that would fail in training fails here, with the row file's name in the message.
"""

from __future__ import annotations

import tempfile
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from smartmodel.config import MODALITIES, MOVED_TO_PREDICT, REMOVED_SETTINGS, ModelConfig, get_config
from smartmodel.errors import DataError, ModelConfigError
from smartmodel.inference.predict_config import PredictConfig
from smartmodel.train.train_config import TrainConfig, load_train_config

from .toml_writer import toml_text

ROWS_DIR = Path(__file__).parent / "rows"
BASE_PIPELINE = Path(__file__).parents[1] / "pipelines" / "train_small.toml"

SET_BY_RUNNER = {"seed": "--seed", "max_minutes": "--minutes", "modality": "the row's modality", "name": "the row"}
KNOWN_KEYS = {  # table ("": the file's top level) → its keys
    "": {"name", "modality", "description", "model", "train", "predict"},
    "model": {f.name for f in fields(ModelConfig)} - {"name", "modality"},
    "train": {f.name for f in fields(TrainConfig)} - {"model", "overrides", "predict", "seed", "max_minutes"},
    "predict": {f.name for f in fields(PredictConfig)},
}
WHERE_KNOWN = {  # where a reader finds a table's keys
    "": "name, modality, description, [model], [train], [predict]",
    "model": "the maps of ModelConfig (src/smartmodel/config.py)",
    "train": "the maps of TrainConfig (src/smartmodel/train/train_config.py) but seed and max_minutes",
    "predict": "the maps of PredictConfig (src/smartmodel/inference/predict_config.py)",
}


class RowError(Exception):
    """A row file that cannot run; the message names the file and the key."""


@dataclass(frozen=True)
class Row:
    path: Path
    name: str
    modality: str
    description: str
    model: dict
    train: dict
    predict: dict

    def pipeline(self, **runner) -> dict:
        """pipelines/train_small.toml with this row's modality and tables; ``runner``: the runner's [train]
        settings (seed, max_minutes), so that the file says how its run was trained."""
        base = tomllib.loads(BASE_PIPELINE.read_text())
        overrides = {**base["model"].get("overrides", {}), "modality": self.modality, **self.model}
        train = dict(self.train)
        if "init_weights" in train and "seed" in runner:  # a run of seed S starts from the checkpoint of seed S
            train["init_weights"] = train["init_weights"].replace("{seed}", str(runner["seed"]))
        return {
            "model": {"config": base["model"]["config"], "overrides": overrides},
            "train": {**base["train"], **train, **runner},
            "predict": {**base.get("predict", {}), **self.predict},
        }

    def pipeline_text(self, **runner) -> str:
        source = f"Written by experiments.run from {BASE_PIPELINE.name} and {self.path.name}."
        header = f"Row {self.name}: {self.description}\n{source}"
        return toml_text(self.pipeline(**runner), header)


def row_path(name: str) -> Path:
    """A row's name (a file of ``ROWS_DIR``), or a path to a row file."""
    return Path(name) if name.endswith(".toml") else ROWS_DIR / f"{name}.toml"


def all_row_paths() -> list[Path]:
    return sorted(ROWS_DIR.glob("*.toml"))


def load_row(path: Path) -> Row:
    """The row of ``path``, checked key by key and value by value (``RowError`` otherwise)."""
    if not path.is_file():
        names = ", ".join(p.stem for p in all_row_paths())
        raise RowError(f"{path}: no such row file (the rows: {names})")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RowError(f"{path}: malformed TOML ({exc})") from None
    _check_keys(path, "", data)
    for key in ("name", "modality", "description"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise RowError(f"{path}: {key} must be a non-empty string")
    if data["name"] != path.stem:
        raise RowError(f"{path}: name = {data['name']!r} must be the file's name {path.stem!r}")
    if data["modality"] not in MODALITIES:
        raise RowError(f"{path}: modality = {data['modality']!r}; use one of {', '.join(MODALITIES)}")
    if "\n" in data["description"]:
        raise RowError(f"{path}: description must be one line")
    for table in ("model", "train", "predict"):
        if not isinstance(data.get(table, {}), dict):
            raise RowError(f"{path}: [{table}] must be a table")
        _check_keys(path, table, data.get(table, {}))
    tables = [data.get(table, {}) for table in ("model", "train", "predict")]
    row = Row(path, data["name"], data["modality"], data["description"], *tables)
    _check_values(row)
    return row


def _check_keys(path: Path, table: str, got: dict) -> None:
    bad = sorted(set(got) - KNOWN_KEYS[table])
    if not bad:
        return
    notes = [f"{k} is set by {SET_BY_RUNNER[k]}" for k in bad if k in SET_BY_RUNNER]
    notes += [
        f"{k} was removed after measurement (docs/experiments.md names its commit)"
        for k in bad
        if k in REMOVED_SETTINGS
    ]
    notes += [f"{k} moved to [predict]" for k in bad if k in MOVED_TO_PREDICT]
    section = f"[{table}] " if table else ""
    hint = f" ({'; '.join(notes)})" if notes else ""
    raise RowError(f"{path}: unknown {section}key {', '.join(bad)}{hint}; known: {WHERE_KNOWN[table]}")


def _check_values(row: Row) -> None:
    """The row's pipeline through smartmodel's loader and configuration registry, as `smart train` reads it."""
    with tempfile.TemporaryDirectory() as tmp:
        pipeline = Path(tmp) / "pipeline.toml"
        pipeline.write_text(row.pipeline_text())
        try:
            cfg = load_train_config(pipeline)
            get_config(cfg.model, **cfg.overrides)
        except (ModelConfigError, DataError) as exc:
            raise RowError(f"{row.path}: {str(exc).replace(f'{pipeline}: ', '')}") from None
