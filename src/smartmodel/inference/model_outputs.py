"""Running a model over streamed batches (eval mode, no gradients, on a device), and the batches' own targets as
ground truth: shared by ``smart predict``, validation during training, topology calibration and prior export."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING

import torch

from ..data.contracts import Batch
from ..data.point_norm import denormalise_points
from ..model.postprocess.junction_connectors import ConnectorSettings
from ..train.device import as_float32, autocast, to_device

if TYPE_CHECKING:  # the evaluator is imported where it is used
    from ..evaluation.frame_data import LaneSet


def batched_outputs(
    model: torch.nn.Module, batches: Iterable[Batch], device: torch.device | None = None, precision: str = "fp32"
) -> Iterator[tuple[Batch, dict]]:
    """``(batch, outputs)`` for every batch (already collated, e.g. from ``batch_stream.make_loader``); the model
    is put in eval mode for the run and given back in the mode it had. Outputs are float32."""
    if device is None:
        device = next((p.device for p in model.parameters()), torch.device("cpu"))
    was_training = model.training
    model.eval()
    try:
        with torch.inference_mode():
            for batch in batches:
                batch = to_device(batch, device)
                with autocast(device, precision):
                    out = model(batch)
                yield batch, as_float32(out)
    finally:
        model.train(was_training)


def target_lane_sets(batch: Batch) -> dict[str, LaneSet]:
    """The batch's targets as the evaluator's ground truth (``LaneSet`` per frame id; metres, 11 points a lane)."""
    from ..evaluation.frame_data import LaneSet

    return {
        fid: LaneSet.from_arrays(fid, denormalise_points(t["points"].cpu()).numpy(), t["topology"].cpu().numpy())
        for fid, t in zip(batch["frame_ids"], batch["targets"])
    }


def prediction_lane_sets(
    outputs: dict,
    frame_ids: list[str],
    topology_threshold: float = 0.5,
    connectors: ConnectorSettings | None = None,
    border_snap_m: float = 0.0,
) -> dict[str, LaneSet]:
    """Model outputs as the evaluator's predictions (``LaneSet`` per frame id), without the JSON form: lanes by
    descending score, topology σ(logit − logit(t)), optional junction connectors and border snap as in
    ``model.postprocess``."""
    from ..evaluation.frame_data import LaneSet
    from ..model.postprocess.predictions import frame_arrays

    arrays = frame_arrays(outputs, topology_threshold, connectors, border_snap_m)
    return {fid: LaneSet.from_arrays(fid, p, t, s) for fid, (p, s, t) in zip(frame_ids, arrays)}
