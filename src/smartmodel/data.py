"""A torch dataset that streams rows from the shards: split filtering, JPEG decoding, SD encoding, GT lanes.

Rows are read one row group at a time. Row groups are dealt round-robin to (rank, worker) pairs, so
DDP ranks and DataLoader workers see disjoint parts of the data. Each sample:

    image [3, H, W] float in [0, 1] (the BEV crop resized to the model's input size)
    sd_points [M, 11, 2] (normalised by the region half-extents), sd_attrs [M, 13], sd_mask [M]
    proposals [K, 11, 3] (normalised like the targets), proposal_mask [K], proposal_conf [K], proposal_topology
        [K, K]: the SD baseline's lanes and links for the frame (K = 64, highest confidence first), which the
        model may use as query seeds
    target: {"points": [G, 11, 3] normalised to [0, 1], "topology": [G, G]}, plus frame_id and city
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import torch
from torch.utils.data import IterableDataset, get_worker_info

from smartdata.dataset.gt_export import split_ids
from smartdata.sd.attributes import road_class_index
from smartdata.sd.encoding import attribute_vector, encode_sd
from smartdata.shards.reader import DatasetReader

from .baselines.sd_baseline import sd_baseline_frame
from .errors import DataError
from .model.heads import normalise_points

HALF_EXTENT = np.array([50.0, 25.0], dtype=np.float32)
MAX_PROPOSALS = 64  # SD-baseline lane proposals kept per frame (highest confidence first)
COLUMNS = ["frame_id", "city", "sat_jpeg", "sd_points", "sd_highway", "sd_lanes", "sd_oneway", "lane_points", "lane_succ"]


def encode_row(row: dict, image_hw: tuple[int, int], max_polylines: int, num_points: int = 11) -> dict:
    img = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise DataError(f"frame {row['frame_id']}: sat_jpeg does not decode")
    img = cv2.cvtColor(cv2.resize(img, (image_hw[1], image_hw[0]), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
    polys = [np.asarray(p, np.float32) for p in row["sd_points"]]
    attrs = [attribute_vector(road_class_index(h), l, o) for h, l, o in zip(row["sd_highway"], row["sd_lanes"], row["sd_oneway"])]
    enc = encode_sd(polys, attrs, max_polylines, num_points)
    lanes = torch.tensor(np.asarray(row["lane_points"], np.float32).reshape(-1, num_points, 3))
    n = len(lanes)
    topo = torch.zeros(n, n)
    for i, succ in enumerate(row["lane_succ"]):
        for j in succ:
            topo[i, j] = 1.0
    guess = sd_baseline_frame(row["sd_points"], row["sd_highway"], row["sd_lanes"], row["sd_oneway"])
    order = sorted(range(len(guess["lane_centerline"])), key=lambda i: -guess["lane_centerline"][i]["confidence"])[:MAX_PROPOSALS]
    proposals = torch.full((MAX_PROPOSALS, num_points, 3), 0.5)
    prop_mask = torch.zeros(MAX_PROPOSALS, dtype=torch.bool)
    prop_conf = torch.zeros(MAX_PROPOSALS)
    prop_topo = torch.zeros(MAX_PROPOSALS, MAX_PROPOSALS)
    for k, i in enumerate(order):
        lane = guess["lane_centerline"][i]
        proposals[k] = normalise_points(torch.tensor(lane["points"], dtype=torch.float32))
        prop_mask[k], prop_conf[k] = True, lane["confidence"]
    if order:
        links = torch.tensor(guess["topology_lclc"], dtype=torch.float32).reshape(len(guess["lane_centerline"]), -1)
        prop_topo[: len(order), : len(order)] = links[order][:, order]
    return {
        "frame_id": row["frame_id"],
        "proposals": proposals,
        "proposal_mask": prop_mask,
        "proposal_conf": prop_conf,
        "proposal_topology": prop_topo,
        "city": row.get("city", ""),
        "image": torch.from_numpy(img).permute(2, 0, 1).float() / 255.0,
        "sd_points": torch.from_numpy(enc.points / HALF_EXTENT),
        "sd_attrs": torch.from_numpy(enc.attributes),
        "sd_mask": torch.from_numpy(enc.mask),
        "target": {"points": normalise_points(lanes), "topology": topo},
    }


def rotate_180(sample: dict) -> dict:
    """The same scene turned half a turn about the ego (x → −x, y → −y): the crop rotated, SD, proposal and lane
    points negated (in [0, 1] after normalisation: 1 − v for x and y), order and topology unchanged. Right-hand
    traffic stays right-hand, so this is a valid training augmentation (a mirror image would not be)."""
    pts = sample["target"]["points"].clone()
    pts[..., :2] = 1.0 - pts[..., :2]
    prop = sample["proposals"].clone()
    prop[..., :2] = 1.0 - prop[..., :2]
    return {**sample,
            "image": torch.flip(sample["image"], dims=(1, 2)),
            "sd_points": -sample["sd_points"] * sample["sd_mask"][:, None, None],
            "proposals": prop,
            "target": {"points": pts, "topology": sample["target"]["topology"]}}


def collate(samples: list[dict]) -> dict:
    batch = {k: torch.stack([s[k] for s in samples])
             for k in ("image", "sd_points", "sd_attrs", "sd_mask", "proposals", "proposal_mask", "proposal_conf", "proposal_topology")}
    batch["targets"] = [s["target"] for s in samples]
    batch["frame_ids"] = [s["frame_id"] for s in samples]
    batch["cities"] = [s["city"] for s in samples]
    return batch


class ShardDataset(IterableDataset):
    def __init__(self, data_dir: str | Path, split: str | None, image_hw: tuple[int, int], max_polylines: int,
                 splits_file: str | Path | None = None, rank: int = 0, world_size: int = 1, frame_ids: set[str] | None = None) -> None:
        self.data_dir = Path(data_dir)
        self.reader = DatasetReader(self.data_dir)
        self.keep = frame_ids if frame_ids is not None else split_ids(self.data_dir, split, splits_file)
        self.image_hw, self.max_polylines = image_hw, max_polylines
        self.rank, self.world_size = rank, world_size
        self.groups = [(p, g) for p in self.reader.shard_paths for g in range(pq.ParquetFile(p).num_row_groups)]
        if not self.groups:
            raise DataError(f"{self.data_dir}: the dataset has no rows")

    def _my_groups(self) -> list[tuple[Path, int]]:
        info = get_worker_info()
        wid, nw = (info.id, info.num_workers) if info else (0, 1)
        slot, slots = self.rank * nw + wid, self.world_size * nw
        return [g for k, g in enumerate(self.groups) if k % slots == slot]

    def __iter__(self):
        for path, g in self._my_groups():
            for row in pq.ParquetFile(path).read_row_group(g, columns=COLUMNS).to_pylist():
                if self.keep is None or row["frame_id"] in self.keep:
                    yield encode_row(row, self.image_hw, self.max_polylines)

    def frame_ids(self) -> list[str]:
        ids = self.reader.frame_ids()
        return [i for i in ids if self.keep is None or i in self.keep]


def load_samples(data_dir: str | Path, split: str | None, image_hw, max_polylines, splits_file=None, frame_ids=None) -> list[dict]:
    return list(ShardDataset(data_dir, split, image_hw, max_polylines, splits_file, frame_ids=frame_ids))
