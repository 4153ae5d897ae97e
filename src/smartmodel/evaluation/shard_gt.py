"""Ground truth straight from a dataset folder of Parquet shards (schema v1: ``lane_points``, ``lane_succ``)."""

from __future__ import annotations

from pathlib import Path

from smartdata.dataset.gt_export import ground_truth_json

from .frame_data import LaneSet
from .mapping import lane_sets_from_mapping


def gt_from_dataset(
    dataset_dir: Path, split: str | None = None, splits_file: str | Path | None = None
) -> dict[str, LaneSet]:
    return lane_sets_from_mapping(ground_truth_json(dataset_dir, split, splits_file), True, str(dataset_dir))
