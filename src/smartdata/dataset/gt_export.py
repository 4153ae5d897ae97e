"""A dataset's ground truth in the evaluator's JSON form (optionally one split)."""

from __future__ import annotations

from pathlib import Path

from ..shards.reader import DatasetReader
from ..storage.location import as_location
from ..storage.object_path import ObjectPath
from .split_file import split_ids


def ground_truth_json(
    dataset_dir: str | Path | ObjectPath, split: str | None = None, splits_file: str | Path | ObjectPath | None = None
) -> dict:
    d = as_location(dataset_dir)
    keep = split_ids(d, split, splits_file)
    out = {}
    cols = ["frame_id", "city", "lane_points", "lane_succ", "lane_type"]
    for row in DatasetReader(d).iter_rows(columns=cols, frame_ids=keep):
        n = len(row["lane_points"])
        topo = [[0] * n for _ in range(n)]
        for i, succ in enumerate(row["lane_succ"]):
            for j in succ:
                topo[i][j] = 1
        out[row["frame_id"]] = {
            "city": row["city"],
            "lane_centerline": [
                {"id": i, "points": pts, "lane_type": t}
                for i, (pts, t) in enumerate(zip(row["lane_points"], row["lane_type"]))
            ],
            "topology_lclc": topo,
        }
    return out
