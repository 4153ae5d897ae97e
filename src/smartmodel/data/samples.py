"""One shard row → one model sample (``contracts.Sample``), the half-turn augmentation, and batching.

Encoding (done in the data-loader workers): JPEG decode and resize to the model's input size, SD polylines
resampled and padded (``smartdata.sd.encoding``), the SD baseline's lane guesses as query proposals (the
``MAX_PROPOSALS`` most confident, with their links), and the ground-truth lanes and links as targets.
"""

from __future__ import annotations

from typing import cast

import cv2
import numpy as np
import torch

from smartdata.registration.crop_correction import CropCorrection
from smartdata.sd.attributes import road_class_index
from smartdata.sd.baseline import sd_baseline_lanes
from smartdata.sd.encoding import attribute_vector, encode_sd

from .contracts import BATCH_TENSOR_KEYS, Batch, DenseTarget, ProposalSlots, Sample, Target
from .crop_jpeg import decode_jpeg
from .dense_targets import rasterise_lanes, rotate_dense_180
from .point_norm import HALF_EXTENT_M, normalise_points
from .proposal_slots import proposal_slots

# One OpenCV thread per process. Decoding runs in data-loader workers forked from this process; an OpenCV thread
# pool started here would not survive the fork (a worker calling into it waits forever for threads it does not have).
cv2.setNumThreads(1)

MAX_PROPOSALS = 64  # SD-baseline lane proposals kept per frame (highest confidence first)
COLUMNS = [
    "frame_id",
    "city",
    "sat_jpeg",
    "sd_points",
    "sd_highway",
    "sd_lanes",
    "sd_oneway",
    "lane_points",
    "lane_succ",
    "city_heading_rad",  # imagery registration (``imagery_registration``)
    "sat_res_m_per_px",
    "sat_source",
]


def decode_image(row: dict, image_hw: tuple[int, int], correction: CropCorrection | None = None) -> torch.Tensor:
    """``sat_jpeg`` → [3, H, W] float32 RGB in [0, 1] at the model's input size; with a ``correction`` (the
    dataset's registration, ``imagery_registration``) the crop is first moved onto the HD map."""
    img = decode_jpeg(row)
    if correction:
        img = correction.apply(img, row)
    img = cv2.resize(img, (image_hw[1], image_hw[0]), interpolation=cv2.INTER_AREA)
    img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return torch.from_numpy(img).permute(2, 0, 1).float() / 255.0


def _proposals(row: dict, num_points: int) -> ProposalSlots:
    guess = sd_baseline_lanes(row["sd_points"], row["sd_highway"], row["sd_lanes"], row["sd_oneway"])
    return proposal_slots(guess.points, guess.confidence, guess.topology, MAX_PROPOSALS, num_points)


def encode_row(
    row: dict,
    image_hw: tuple[int, int],
    max_polylines: int,
    num_points: int = 11,
    dense_hw: tuple[int, int] | None = None,
    correction: CropCorrection | None = None,
) -> Sample:
    """``dense_hw``: also rasterise the dense lane targets (``dense_targets``) on an H × W ego grid;
    ``correction``: move the crop onto the HD map first (``decode_image``)."""
    polys = [np.asarray(p, np.float32) for p in row["sd_points"]]
    attrs = [
        attribute_vector(road_class_index(h), n, o)
        for h, n, o in zip(row["sd_highway"], row["sd_lanes"], row["sd_oneway"])
    ]
    enc = encode_sd(polys, attrs, max_polylines, num_points)
    lanes = torch.tensor(np.asarray(row["lane_points"], np.float32).reshape(-1, num_points, 3))
    n = len(lanes)
    topo = torch.zeros(n, n)
    for i, succ in enumerate(row["lane_succ"]):
        for j in succ:
            topo[i, j] = 1.0
    target: Target = {"points": normalise_points(lanes), "topology": topo}
    if dense_hw is not None:
        dense = rasterise_lanes(lanes.numpy(), *dense_hw)
        target["dense"] = cast(DenseTarget, {k: torch.from_numpy(v) for k, v in dense.items()})  # its keys, as tensors
    return {
        "frame_id": row["frame_id"],
        "city": row.get("city", ""),
        "image": decode_image(row, image_hw, correction),
        "sd_points": torch.from_numpy(enc.points / HALF_EXTENT_M),
        "sd_attrs": torch.from_numpy(enc.attributes),
        "sd_mask": torch.from_numpy(enc.mask),
        **_proposals(row, num_points),
        "target": target,
    }


def rotate_180(sample: Sample) -> Sample:
    """The same scene turned half a turn about the ego (x → −x, y → −y): the crop rotated, SD, proposal and lane
    points negated (in [0, 1] after normalisation: 1 − v for x and y), order and topology unchanged. Right-hand
    traffic stays right-hand, so this is a valid training augmentation (a mirror image would not be)."""
    pts = sample["target"]["points"].clone()
    pts[..., :2] = 1.0 - pts[..., :2]
    prop = sample["proposals"].clone()
    prop[..., :2] = 1.0 - prop[..., :2]
    target: Target = {"points": pts, "topology": sample["target"]["topology"]}
    if "dense" in sample["target"]:
        target["dense"] = rotate_dense_180(sample["target"]["dense"])
    return {
        **sample,
        "image": torch.flip(sample["image"], dims=(1, 2)),
        "sd_points": -sample["sd_points"] * sample["sd_mask"][:, None, None],
        "proposals": prop,
        "target": target,
    }


def collate(samples: list[Sample]) -> Batch:
    t = {k: torch.stack([s[k] for s in samples]) for k in BATCH_TENSOR_KEYS}
    return {
        "image": t["image"],
        "sd_points": t["sd_points"],
        "sd_attrs": t["sd_attrs"],
        "sd_mask": t["sd_mask"],
        "proposals": t["proposals"],
        "proposal_mask": t["proposal_mask"],
        "proposal_conf": t["proposal_conf"],
        "proposal_topology": t["proposal_topology"],
        "targets": [s["target"] for s in samples],
        "frame_ids": [s["frame_id"] for s in samples],
        "cities": [s["city"] for s in samples],
    }
