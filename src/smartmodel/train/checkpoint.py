"""Checkpoints: ``save_checkpoint`` (atomic), ``load_checkpoint`` (``weights_only=True``: plain data and tensors
only, so a handed-over file cannot run code), ``load_model`` (a checkpoint or run folder → model in eval mode).

A checkpoint holds ``model`` / ``optimizer`` / ``scheduler`` / ``scaler`` state, the optimiser ``step``, the
model configuration and the training configuration as plain dicts, and ``format`` (this module's version).
"""

from __future__ import annotations

import os
import pickle
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from smartdata.atomic import default_file_mode, make_temp, raise_if_disk_full
from smartdata.shards.writer import file_sha256

from ..config import ModelConfig, config_from_checkpoint
from ..errors import DataError
from ..inference.predict_config import PredictConfig, predict_config_of

if TYPE_CHECKING:  # the model is built where it is loaded
    from ..model.smart import SMART
    from .train_config import TrainConfig

FORMAT = 1
LAST = "last.pt"


def checkpoint_path(ckpt: str | Path) -> Path:
    """``ckpt`` itself, or ``<ckpt>/last.pt`` for a run folder."""
    p = Path(ckpt)
    return p / LAST if p.is_dir() else p


def save_checkpoint(
    path: Path,
    *,
    model: torch.nn.Module,
    opt: torch.optim.Optimizer,
    sched: torch.optim.lr_scheduler.LRScheduler,
    scaler: torch.amp.GradScaler,
    step: int,
    mcfg: ModelConfig,
    tcfg: TrainConfig,
    elapsed_s: float = 0.0,
) -> None:
    core: torch.nn.Module = getattr(model, "module", model)  # the model inside a DDP wrapper
    state = {
        "format": FORMAT,
        "model": core.state_dict(),
        "optimizer": opt.state_dict(),
        "scheduler": sched.state_dict(),
        "scaler": scaler.state_dict(),
        "step": step,
        "elapsed_s": elapsed_s,
        "model_config": mcfg.to_json(),
        "train_config": asdict(tcfg),
    }
    fd, tmp = make_temp(path)
    os.close(fd)
    try:
        torch.save(state, tmp)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        raise_if_disk_full(exc, path)  # one line naming the file; the previous checkpoint stays as it was
        raise


def load_checkpoint(ckpt: str | Path) -> dict:
    p = checkpoint_path(ckpt)
    if not p.is_file():
        hint = " (train into this folder first, or drop --resume)" if Path(ckpt).is_dir() else ""
        raise DataError(f"{p}: checkpoint not found{hint}")
    if p.stat().st_size == 0:
        raise DataError(f"{p}: not a smart checkpoint (the file is empty)")
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols of files that are not ours
            warnings.simplefilter("ignore")
            state = torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise DataError(
            f"{p}: not a smart checkpoint (it holds Python objects other than tensors and plain data, which "
            "smart never loads)"
        ) from None
    except EOFError as exc:
        raise DataError(f"{p}: not a smart checkpoint, or a truncated one ({_first_line(exc)})") from None
    except PermissionError:
        raise DataError(f"{p}: cannot read the checkpoint (permission denied)") from None
    except Exception as exc:  # noqa: BLE001  text, a zip of something else, a truncated file: torch raises anything
        raise DataError(f"{p}: not a smart checkpoint, or a truncated one ({_first_line(exc)})") from None
    if not isinstance(state, dict) or not {"model", "model_config", "step"} <= set(state):
        raise DataError(f"{p}: not a smart checkpoint (no model / model_config / step entries)")
    if not isinstance(state["model"], dict) or not isinstance(state["model_config"], dict):
        raise DataError(f"{p}: not a smart checkpoint (model / model_config are not tables)")
    return state


def _first_line(exc: BaseException) -> str:
    """The first line of torch's message (some span pages), or the exception's name (``KeyError: 101``)."""
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return (f"{type(exc).__name__}: {first}" if isinstance(exc, (KeyError, IndexError)) or not first else first)[:160]


def file_digest(ckpt: str | Path) -> str:
    """sha256 of the checkpoint file: ties derived files (the topology calibration) to the weights they came from."""
    return file_sha256(checkpoint_path(ckpt))


@dataclass(frozen=True)
class LoadedModel:
    """A checkpoint ready to predict: the model in eval mode, its configuration, its postprocess function and the
    prediction settings it was trained with (``[predict]``)."""

    model: SMART
    config: ModelConfig
    postprocess: Callable
    predict: PredictConfig


def load_run(ckpt: str | Path, device: torch.device | None = None) -> LoadedModel:
    """A checkpoint or run folder → ``LoadedModel``."""
    from ..model.build import build

    state = load_checkpoint(ckpt)
    mcfg = config_from_checkpoint(state["model_config"])
    model, _, postprocess = build(mcfg)
    model.load_state_dict(state["model"])
    model.eval()
    if device is not None:
        model.to(device)
    return LoadedModel(model, mcfg, postprocess, predict_config_of(state))


def load_model(ckpt: str | Path, device: torch.device | None = None) -> tuple[SMART, ModelConfig, Callable]:
    """(model in eval mode, model config, postprocess) from a checkpoint or run folder."""
    run = load_run(ckpt, device)
    return run.model, run.config, run.postprocess
