"""Running a model over streamed batches (eval mode, no gradients, on a device), and the batches' own targets as
ground truth: shared by ``smart predict``, validation during training, topology calibration and prior export."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import torch

from .device import autocast, to_device
from .point_norm import denormalise_points


def batched_outputs(
    model, batches: Iterable[dict], device: torch.device | None = None, precision: str = "fp32"
) -> Iterator[tuple[dict, dict]]:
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
                yield (
                    batch,
                    {k: v.float() if torch.is_tensor(v) and v.is_floating_point() else v for k, v in out.items()},
                )
    finally:
        model.train(was_training)


def targets_as_gt(batch: dict) -> dict:
    """The batch's targets in the evaluator's JSON form, keyed by frame id (metres, 11 points per lane)."""
    return {
        fid: {
            "lane_centerline": [
                {"id": k, "points": p.tolist()} for k, p in enumerate(denormalise_points(t["points"].cpu()))
            ],
            "topology_lclc": t["topology"].int().tolist(),
        }
        for fid, t in zip(batch["frame_ids"], batch["targets"])
    }
