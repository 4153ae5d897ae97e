"""Running a model over samples in batches (eval mode, no gradients), and the samples' own targets as
ground truth: shared by ``smart predict``, validation during training and topology calibration."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import torch

from .data import collate
from .model.heads import denormalise_points


def batched_outputs(model, samples: Iterable[dict], batch_size: int = 8) -> Iterator[tuple[dict, dict]]:
    """``(batch, outputs)`` per ``batch_size`` samples (the last batch may be shorter); the model is put in
    eval mode for the run and given back in the mode it had."""
    was_training = model.training
    model.eval()
    try:
        buf = []
        with torch.no_grad():
            for s in samples:
                buf.append(s)
                if len(buf) == batch_size:
                    batch = collate(buf)
                    yield batch, model(batch)
                    buf = []
            if buf:
                batch = collate(buf)
                yield batch, model(batch)
    finally:
        model.train(was_training)


def targets_as_gt(batch: dict) -> dict:
    """The batch's targets in the evaluator's JSON form, keyed by frame id (metres, 11 points per lane)."""
    return {fid: {"lane_centerline": [{"id": k, "points": p.tolist()} for k, p in enumerate(denormalise_points(t["points"]))],
                  "topology_lclc": t["topology"].int().tolist()}
            for fid, t in zip(batch["frame_ids"], batch["targets"])}
