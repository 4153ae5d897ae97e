"""Ground truth straight from a dataset folder of Parquet shards (schema v1: ``lane_points``, ``lane_succ``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from ..errors import EvaluationInputError
from .frame_data import LaneSet


def split_frame_ids(dataset_dir: Path, split: str | None, splits_file: str | Path | None) -> set[str] | None:
    """Frame ids of ``split`` from ``splits_file`` (default ``<dataset>/splits.json``); None = every frame."""
    if split is None:
        return None
    path = Path(splits_file) if splits_file else dataset_dir / "splits.json"
    if not path.is_file():
        raise EvaluationInputError(
            f"{path}: no splits file; run `smart dataset split {dataset_dir} --geo-disjoint --out {path}` or pass --splits"
        )
    try:
        splits = json.loads(path.read_text())
    except ValueError as exc:
        raise EvaluationInputError(f"{path}: malformed splits JSON ({exc})") from None
    if split not in splits:
        raise EvaluationInputError(f"{path}: no split {split!r}; it has {sorted(splits)}")
    return set(splits[split])


def shard_paths(dataset_dir: Path) -> list[Path]:
    shards = sorted(dataset_dir.glob("shards/*.parquet")) or sorted(dataset_dir.glob("*.parquet"))
    if not shards:
        raise EvaluationInputError(f"{dataset_dir}: no Parquet shards (expected shards/*.parquet)")
    return shards


def gt_from_dataset(dataset_dir: Path, split: str | None = None, splits_file: str | Path | None = None) -> dict[str, LaneSet]:
    keep = split_frame_ids(dataset_dir, split, splits_file)
    out: dict[str, LaneSet] = {}
    for shard in shard_paths(dataset_dir):
        table = pq.read_table(shard, columns=["frame_id", "city", "lane_points", "lane_succ"])
        for row in table.to_pylist():
            fid = row["frame_id"]
            if keep is not None and fid not in keep:
                continue
            lanes = [{"points": pts} for pts in row["lane_points"]]
            n = len(lanes)
            topo = np.zeros((n, n), dtype=np.int8)
            for i, succ in enumerate(row["lane_succ"]):
                for j in succ:
                    topo[i, j] = 1
            out[fid] = LaneSet.build(fid, lanes, topo, True, {"city": row["city"]})
    return out
