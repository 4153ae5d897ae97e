"""``[train] init_weights``: a new run starts from the weights of another run (fine-tuning), with a fresh optimiser,
schedule and step count. Typical use: a model trained on simulated worlds fine-tuned on a user's real imagery.

The checkpoint must hold the same model (configuration and modality): every tensor by name and shape. A mismatch
is refused with one line naming the first tensor that differs, never loaded in part.
"""

from __future__ import annotations

from pathlib import Path

import torch

from ..errors import DataError
from .checkpoint import checkpoint_path, file_digest, load_checkpoint

INIT_FILE = "init_weights.json"  # RUN/init_weights.json: where the starting weights came from


def load_init_weights(core: torch.nn.Module, ckpt: str | Path, model_label: str) -> dict:
    """Copy the weights of ``ckpt`` (a checkpoint or run folder) into ``core`` (the model ``model_label``:
    configuration / modality); returns the record of ``INIT_FILE`` (the checkpoint's path, its sha256 and the
    step it was trained to)."""
    path = checkpoint_path(ckpt)
    if not path.is_file():
        raise DataError(f"{path}: [train] init_weights names no checkpoint (give a run folder with last.pt, or a .pt)")
    state = load_checkpoint(path)
    theirs: dict = state["model"]
    ours = core.state_dict()
    there = state["model_config"]
    label = f"{there.get('name')} / {there.get('modality')}"
    missing = sorted(set(ours) - set(theirs))
    extra = sorted(set(theirs) - set(ours))
    wrong = sorted(k for k in set(ours) & set(theirs) if tuple(ours[k].shape) != tuple(theirs[k].shape))
    if missing or extra or wrong:
        if wrong:
            k = wrong[0]
            first = f"{k}: {tuple(ours[k].shape)} here, {tuple(theirs[k].shape)} there"
        else:
            first = f"{(missing or extra)[0]}: {'absent there' if missing else 'absent here'}"
        raise DataError(
            f"{path}: [train] init_weights holds another model ({label}) than the one trained ({model_label}): "
            f"{len(missing) + len(extra) + len(wrong)} tensors differ, first {first}; start from a checkpoint of the "
            "same configuration and modality"
        )
    core.load_state_dict(theirs)
    return {"checkpoint": str(path), "sha256": file_digest(path), "step": int(state["step"]), "model": label}
