"""Dense lane targets rasterised on an ego-frame grid: where the centrelines are, which way they run, and how far.

The grid covers the region of interest in the BEV convention (DESIGN.md): H rows along x (row 0 at the front,
x = x_max − (r + ½)·Δx) and W columns along y (column 0 at the left, y = y_max − (c + ½)·Δy). For every cell
centre p and the ground-truth centrelines (polylines in ego metres):

    d(p)       = distance from p to the nearest centreline segment                              [metres]
    heat(p)    = exp(−d² / 2σ²) with σ = ``sigma_m`` (1 on a lane, ≈ 0 a few metres away)
    dir(p)     = unit tangent (x, y) of that nearest segment, in the direction of travel
    offset(p)  = (nearest point − p) in metres (x, y): where the centreline is, from the cell
    band(p)    = d(p) ≤ ``band_m``: the cells where dir and offset are supervised
    ends(p)    = exp(−e² / 2σₑ²), e = distance from p to the nearest lane start or end point, σₑ = ``end_sigma_m``
                 (lanes begin and end at junction borders: ``lane_tracing`` cuts its traced paths there)

Computed per sample by the data loader (NumPy: cells × segments distances, x and y apart). With ``num_workers = 0``
(``pipelines/train_small.toml``) that is the training process's own CPU time: the [cells, segments, 2] broadcast it
replaced took 16 % of a satellite-only ``smart_small`` step on one thread (cProfile, 100 steps); this one is 2.8 ×
faster on real AV2 lane graphs, with the same targets bit for bit (``benchmarks/bench_dense_targets.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

if TYPE_CHECKING:  # torch is imported where it is used
    import torch

    from .contracts import DenseTarget


@dataclass(frozen=True)
class DenseTargetConfig:
    sigma_m: float = 0.75  # heatmap width
    band_m: float = 3.0  # direction and offset are supervised within this distance of a centreline
    end_sigma_m: float = 1.0  # width of the lane start / end heatmap


def cell_centres(h: int, w: int, region: EgoRegion = DEFAULT_REGION) -> np.ndarray:
    """[H, W, 2] ego (x, y) metres of every cell centre."""
    dx, dy = region.length_m / h, region.width_m / w
    x = region.x_max_m - (np.arange(h) + 0.5) * dx
    y = region.y_max_m - (np.arange(w) + 0.5) * dy
    return np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1)


def rasterise_lanes(
    lanes_m: np.ndarray,
    h: int,
    w: int,
    cfg: DenseTargetConfig = DenseTargetConfig(),
    region: EgoRegion = DEFAULT_REGION,
) -> dict[str, np.ndarray]:
    """``lanes_m`` [G, P, ≥2] centrelines in ego metres → ``heat`` [H, W], ``direction`` [2, H, W],
    ``offset`` [2, H, W] (metres), ``band`` [H, W] bool, ``ends`` [H, W]; all float32 but ``band``."""
    centres = cell_centres(h, w, region).reshape(-1, 2)  # [N, 2]
    if len(lanes_m) == 0:
        zeros = np.zeros((2, h, w), np.float32)
        return {
            "heat": np.zeros((h, w), np.float32),
            "direction": zeros,
            "offset": zeros.copy(),
            "band": np.zeros((h, w), bool),
            "ends": np.zeros((h, w), np.float32),
        }
    pts = np.asarray(lanes_m, np.float64)[..., :2]
    a = pts[:, :-1].reshape(-1, 2)  # [S, 2] segment starts
    ab = pts[:, 1:].reshape(-1, 2) - a
    length2 = np.maximum((ab**2).sum(-1), 1e-12)
    d, k, offset = nearest_segment(centres, a, ab, length2)
    tangent = ab[k] / np.sqrt(length2[k])[:, None]
    band = d <= cfg.band_m
    heat = np.exp(-(d**2) / (2 * cfg.sigma_m**2))
    endpoints = np.concatenate([pts[:, 0], pts[:, -1]])  # [2G, 2]
    e2 = ((centres[:, None, :] - endpoints[None]) ** 2).sum(-1).min(axis=1)
    ends = np.exp(-e2 / (2 * cfg.end_sigma_m**2))
    return {
        "heat": heat.reshape(h, w).astype(np.float32),
        "direction": (tangent * band[:, None]).T.reshape(2, h, w).astype(np.float32),
        "offset": (offset * band[:, None]).T.reshape(2, h, w).astype(np.float32),
        "band": band.reshape(h, w),
        "ends": ends.reshape(h, w).astype(np.float32),
    }


def nearest_segment(
    centres: np.ndarray, a: np.ndarray, ab: np.ndarray, length2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For every point ``centres`` [N, 2] the nearest of the segments a → a + ab ([S, 2] each; ``length2`` [S] their
    squared lengths): distance d [N] (metres), segment index k [N], offset [N, 2] (nearest point − point, metres).

    x and y as separate [N, S] planes: the same arithmetic as on [N, S, 2] arrays, bit for bit, without their
    temporaries and axis sums (``benchmarks/bench_dense_targets.py`` times both)."""
    cx, cy = centres[:, :1], centres[:, 1:]
    ax, ay, abx, aby = a[None, :, 0], a[None, :, 1], ab[None, :, 0], ab[None, :, 1]
    t = np.clip(((cx - ax) * abx + (cy - ay) * aby) / length2[None], 0.0, 1.0)  # [N, S]
    ex = (ax + t * abx) - cx
    ey = (ay + t * aby) - cy
    d2 = ex * ex + ey * ey
    k = d2.argmin(axis=1)
    rows = np.arange(len(centres))
    return np.sqrt(d2[rows, k]), k, np.stack([ex[rows, k], ey[rows, k]], axis=-1)


def rotate_dense_180(dense: DenseTarget) -> DenseTarget:
    """The targets of the scene turned half a turn (x → −x, y → −y): the grid flipped on both axes, vectors negated."""
    import torch

    tensors = cast("dict[str, torch.Tensor]", dense)  # every value is a tensor
    flip = {k: torch.flip(v, dims=(-2, -1)) for k, v in tensors.items()}
    flip["direction"] = -flip["direction"]
    flip["offset"] = -flip["offset"]
    return cast("DenseTarget", flip)  # the same keys
