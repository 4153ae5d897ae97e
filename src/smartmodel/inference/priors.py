"""Prior features for online models: export per frame, and a stable ``SmartPrior`` module.

Export: ``PRIORS/part-XXXXX.npz`` (float16 BEV features ``[D, H, W]`` keyed by frame id) and
``PRIORS/index.json`` (frame id → part, the model configuration, the feature layout).

``SmartPrior`` (stable API, version 1), wrapping a trained SMART checkpoint, frozen by default:

* ``bev_queries(batch) -> [B, H·W, D]``: replaces an online model's BEV queries (as for TopoNet);
* ``memory(batch) -> (tokens [B, H·W, D], pos [B, H·W, D])``: keys/values for cross-attention from an
  online model's queries (as for TopoMLP);
* ``from_export(path, frame_ids) -> [B, D, H, W]``: the exported features, without running the model;
* ``from_route(path).at(lat, lon, heading_enu_rad) -> RoutePrior``: the prior precomputed along a route
  (``smart priors route``) at the nearest pose, warped into the current ego frame (``route_lookup``; NumPy, no
  torch needed there: a vehicle may import ``smartmodel.inference.route_lookup.RoutePriors`` directly).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from ..data.contracts import Batch
from ..model.positional import bev_grid_positions, sinusoidal
from ..train.checkpoint import load_model
from ..train.device import resolve_device, to_device

if TYPE_CHECKING:  # NumPy + pyproj only: imported where it is used
    from .route_lookup import RoutePriors

API_VERSION = 1


class SmartPrior(nn.Module):
    def __init__(self, checkpoint: str | Path, freeze: bool = True, device: str | torch.device = "cpu") -> None:
        super().__init__()
        dev = device if isinstance(device, torch.device) else resolve_device(device)
        self.model, self.config, _ = load_model(checkpoint, dev)
        self.frozen = freeze
        if freeze:
            self.model.requires_grad_(False)
            self.model.eval()

    @property
    def feature_shape(self) -> tuple[int, int, int]:
        return (self.config.d_model, self.config.bev_h, self.config.bev_w)

    def bev_features(self, batch: Batch) -> torch.Tensor:
        dev = next(self.model.parameters()).device
        with torch.set_grad_enabled(not self.frozen):
            return self.model.bev_features(to_device(batch, dev))  # [B, D, H, W]

    def bev_queries(self, batch: Batch) -> torch.Tensor:
        return self.bev_features(batch).flatten(2).transpose(1, 2)  # [B, H·W, D]

    def memory(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        tokens = self.bev_queries(batch)
        grid = bev_grid_positions(self.config.bev_h, self.config.bev_w, tokens.device)
        pos = sinusoidal(grid * 2 - 1, tokens.shape[-1] // 4)
        return tokens, pos.unsqueeze(0).expand(tokens.shape[0], -1, -1)

    @staticmethod
    def from_export(path: str | Path, frame_ids: list[str]) -> torch.Tensor:
        root = Path(path)
        index = json.loads((root / "index.json").read_text())
        cache: dict[str, np.lib.npyio.NpzFile] = {}
        out = []
        for fid in frame_ids:
            part = index["frames"][fid]
            if part not in cache:
                cache[part] = np.load(root / part)
            out.append(torch.from_numpy(cache[part][fid].astype(np.float32)))
        return torch.stack(out)

    @staticmethod
    def from_route(path: str | Path, max_distance_m: float | None = None) -> RoutePriors:
        """A route-prior file opened for lookups by pose (``route_lookup.RoutePriors``)."""
        from .route_lookup import DEFAULT_MAX_DISTANCE_M, RoutePriors

        return RoutePriors.open(path, DEFAULT_MAX_DISTANCE_M if max_distance_m is None else max_distance_m)


def export_priors(
    checkpoint: str | Path,
    data_dir: str | Path,
    split: str | None,
    splits_file: str | Path | None,
    out: str | Path,
    frames_per_part: int = 256,
    batch_size: int = 4,
    device: str = "auto",
    workers: int | None = None,
) -> dict:
    """Stream the split through the frozen model; write ``part-XXXXX.npz`` files of ``frames_per_part`` frames
    (each written atomically) and ``index.json`` last."""
    from smartdata.atomic import atomic_write_json

    from ..data.batch_stream import inference_loader

    prior = SmartPrior(checkpoint, device=device)
    loader, _ = inference_loader(data_dir, split, splits_file, prior.config, batch_size, workers)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    index: dict[str, Any] = {  # index.json
        "api_version": API_VERSION,
        "dtype": "float16",
        "layout": "[D, H, W]: H along x (row 0 = front), W along y (column 0 = left)",
        "model_config": prior.config.to_json(),
        "frames": {},
    }
    part: dict[str, np.ndarray] = {}
    n_part = 0

    def flush_part() -> None:
        nonlocal n_part, part
        if not part:
            return
        name = f"part-{n_part:05d}.npz"
        tmp = root / f".tmp-{name}"
        with open(tmp, "wb") as fh:
            np.savez(fh, **part)  # type: ignore[arg-type]  # keys are frame ids, never the allow_pickle flag
        tmp.replace(root / name)
        for fid in part:
            index["frames"][fid] = name
        n_part += 1
        part = {}

    with torch.inference_mode():
        for batch in loader:
            feats = prior.bev_features(batch).float().cpu().numpy().astype(np.float16)
            for fid, f in zip(batch["frame_ids"], feats):
                part[fid] = f
            if len(part) >= frames_per_part:
                flush_part()
    flush_part()
    atomic_write_json(root / "index.json", index)
    return index
