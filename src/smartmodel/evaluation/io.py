"""Reading ground truth and predictions for the evaluator, by the path's suffix.

* ``.json``: our JSON form (see ``mapping``): straight into arrays with simdjson (``json_fast``) when the file is
  regular, else parsed with msgspec, with the standard library's parser as the fallback for files msgspec rejects
  (``NaN`` tokens), so that such files get the evaluator's own error message;
* ``.pkl`` / ``.pickle``: the official OpenLane-V2 submission pickle, or OpenLane-V2 ground-truth pickles;
* ``.npz``: the compact binary form (``lanes_npz``), written by ``write.write_predictions``;
* a folder: a dataset of our Parquet shards (ground truth from ``lane_points`` / ``lane_succ``).

Parsing creates millions of small lists; the cyclic garbage collector is paused meanwhile (it would otherwise walk
them again and again: orjson took 4.2 s with it on and 1.0 s with it paused on 189 MB of predictions).
"""

from __future__ import annotations

import gc
import json
import pickle
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..errors import EvaluationInputError
from .frame_data import LaneSet
from .json_fast import lane_sets_from_json_file
from .mapping import frame_key, lane_sets_from_mapping

__all__ = ["frame_key", "lane_sets_from_mapping", "load_lane_sets", "read_json"]

PICKLE_SUFFIXES = (".pkl", ".pickle")


@contextmanager
def gc_paused() -> Iterator[None]:
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def read_json(path: Path) -> Any:
    import msgspec

    data = path.read_bytes()
    try:
        return msgspec.json.decode(data)
    except msgspec.DecodeError:
        return json.loads(data)  # NaN / Infinity tokens, which the lane checks then report by frame and lane


def load_lane_sets(
    path: str | Path, is_gt: bool, split: str | None = None, splits_file: str | None = None
) -> dict[str, LaneSet]:
    p = Path(path)
    if p.is_dir():
        from .shard_gt import gt_from_dataset

        return gt_from_dataset(p, split=split, splits_file=splits_file)
    if not p.is_file():
        raise EvaluationInputError(f"{p}: file not found")
    if p.suffix == ".npz":
        from .lanes_npz import read_lanes_npz

        return read_lanes_npz(p, is_gt)
    with gc_paused():
        try:
            if p.suffix in PICKLE_SUFFIXES:
                with p.open("rb") as fh:
                    data = pickle.load(fh)
            else:
                fast = lane_sets_from_json_file(p, is_gt)  # None unless the file is regular: then the general path
                if fast is not None:
                    return fast
                data = read_json(p)
        except (OSError, ValueError, pickle.UnpicklingError, EOFError) as exc:
            raise EvaluationInputError(f"{p}: cannot read ({type(exc).__name__}: {exc})") from None
        return lane_sets_from_mapping(data, is_gt, str(p))
