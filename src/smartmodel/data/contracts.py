"""The data contracts passed between the loader, the model, the criterion and inference.

Shapes: B batch, M SD polylines (``sd_max_polylines``), K SD proposals (``MAX_PROPOSALS``), G ground-truth lanes
of one frame, P points per lane (11), Q queries. Points of targets and proposals are normalised to [0, 1] over the
region plus ``POINT_NORM_MARGIN_M`` (``smartmodel.data.point_norm``); SD points are divided by the region half-extents.
"""

from __future__ import annotations

from typing import Literal, TypedDict

import torch


class DenseTarget(TypedDict):
    """``dense_targets.rasterise_lanes`` on the model's dense grid (only when the model has dense heads)."""

    heat: torch.Tensor  # [H, W] float32 in [0, 1]
    direction: torch.Tensor  # [2, H, W] unit tangents (x, y), zero outside the band
    offset: torch.Tensor  # [2, H, W] metres to the nearest centreline, zero outside the band
    band: torch.Tensor  # [H, W] bool
    ends: torch.Tensor  # [H, W] float32 in [0, 1]: near a lane's first or last point


class Target(TypedDict, total=False):
    points: torch.Tensor  # [G, P, 3] float32, normalised to [0, 1]
    topology: torch.Tensor  # [G, G] float32 0/1: lane i's end meets lane j's start
    dense: DenseTarget


class ProposalSlots(TypedDict):
    """The decoder's proposal slots of one frame (``proposal_slots``): the proposal part of a ``Sample``."""

    proposals: torch.Tensor  # [K, P, 3] float32 normalised, 0.5 where masked
    proposal_mask: torch.Tensor  # [K] bool
    proposal_conf: torch.Tensor  # [K] float32
    proposal_topology: torch.Tensor  # [K, K] float32


ProposalKey = Literal["proposals", "proposal_mask", "proposal_conf", "proposal_topology"]
PROPOSAL_KEYS: tuple[ProposalKey, ...] = ("proposals", "proposal_mask", "proposal_conf", "proposal_topology")


class Sample(TypedDict):
    """One encoded shard row (``smartmodel.data.samples.encode_row``)."""

    frame_id: str
    city: str
    image: torch.Tensor  # [3, H, W] float32 RGB in [0, 1], BEV convention (row 0 front, column 0 left)
    sd_points: torch.Tensor  # [M, P, 2] float32 in [-1, 1] (ego metres / half-extents), zero where masked
    sd_attrs: torch.Tensor  # [M, 13] float32
    sd_mask: torch.Tensor  # [M] bool
    proposals: torch.Tensor  # [K, P, 3] float32 normalised, 0.5 where masked
    proposal_mask: torch.Tensor  # [K] bool
    proposal_conf: torch.Tensor  # [K] float32
    proposal_topology: torch.Tensor  # [K, K] float32
    target: Target


class Batch(TypedDict):
    """``smartmodel.data.samples.collate`` of samples: the stacked tensors plus per-frame lists."""

    image: torch.Tensor  # [B, 3, H, W]
    sd_points: torch.Tensor  # [B, M, P, 2]
    sd_attrs: torch.Tensor  # [B, M, 13]
    sd_mask: torch.Tensor  # [B, M]
    proposals: torch.Tensor  # [B, K, P, 3]
    proposal_mask: torch.Tensor  # [B, K]
    proposal_conf: torch.Tensor  # [B, K]
    proposal_topology: torch.Tensor  # [B, K, K]
    targets: list[Target]
    frame_ids: list[str]
    cities: list[str]


class StepBatch(Batch):
    """What ``batch_stream.BatchStream`` yields: a ``Batch`` and the training step it makes."""

    step: int


class ModelOutputs(TypedDict, total=False):
    """What ``SMART.forward`` returns (``aux``: the same keys for every earlier decoder layer)."""

    pred_logits: torch.Tensor  # [B, Q] lane score logits
    pred_points: torch.Tensor  # [B, Q, P, 3] normalised
    pred_topology: torch.Tensor  # [B, Q, Q] link logits (the last decoder layer's)
    queries: torch.Tensor  # [B, Q, D] the decoder's query features
    base_points: torch.Tensor  # [B, Q, P, 3] normalised: the lanes the layer's offsets start from
    query_source: torch.Tensor  # [B, Q] int64: smart.QUERY_FREE, QUERY_SD or QUERY_TRACED
    bev: torch.Tensor  # [B, D, H_bev, W_bev] the prior features
    dense: dict[str, torch.Tensor]  # dense heads, training only: heat/ends logits, direction, offset [B, C, H, W]
    aux: list[dict]


TensorKey = Literal[
    "image", "sd_points", "sd_attrs", "sd_mask", "proposals", "proposal_mask", "proposal_conf", "proposal_topology"
]
BATCH_TENSOR_KEYS: tuple[TensorKey, ...] = (  # the keys that ``collate`` stacks
    "image",
    "sd_points",
    "sd_attrs",
    "sd_mask",
    "proposals",
    "proposal_mask",
    "proposal_conf",
    "proposal_topology",
)
