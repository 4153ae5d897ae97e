"""Seamless value noise on the global web-mercator pixel lattice.

Lattice values come from an integer hash of (cell x, cell y, octave, seed), so any block of any world
renders the same field where blocks meet: no seams between tiles or render blocks.
"""

from __future__ import annotations

import cv2
import numpy as np

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _hash01(ix: np.ndarray, iy: np.ndarray, salt: int) -> np.ndarray:
    """Uniform [0, 1) from integer lattice coordinates (splitmix64 finaliser)."""
    with np.errstate(over="ignore"):
        z = (
            (ix.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15))
            ^ (iy.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F))
            ^ np.uint64(salt & 0xFFFFFFFFFFFF)
        )
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def value_noise(x0: int, y0: int, width: int, height: int, cell_px: int, seed: int, octave: int = 0) -> np.ndarray:
    """Noise in [0, 1), ``[height, width]`` float32, for global pixels x0 … x0+width−1, y0 … y0+height−1.

    Lattice point k sits at global pixel centre k·cell + ½·cell; pixels interpolate bicubically between
    lattice points (one exact affine warp, so neighbouring blocks agree).
    """
    cx0 = x0 // cell_px - 2
    cy0 = y0 // cell_px - 2
    gw = (x0 + width) // cell_px - cx0 + 3
    gh = (y0 + height) // cell_px - cy0 + 3
    iy, ix = np.meshgrid(np.arange(cy0, cy0 + gh), np.arange(cx0, cx0 + gw), indexing="ij")
    grid = _hash01(ix, iy, seed * 1009 + octave * 7919 + cell_px).astype(np.float32)
    # dst pixel i (centre x0 + i + ½) ↔ lattice coordinate (x0 + i + ½)/cell − ½ − cx0
    m = np.array(
        [[1.0 / cell_px, 0.0, (x0 + 0.5) / cell_px - 0.5 - cx0], [0.0, 1.0 / cell_px, (y0 + 0.5) / cell_px - 0.5 - cy0]]
    )
    return cv2.warpAffine(
        grid, m, (width, height), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REFLECT
    )


def fractal_noise(
    x0: int,
    y0: int,
    width: int,
    height: int,
    seed: int,
    cells: tuple[int, ...] = (256, 64, 16, 4),
    gains: tuple[float, ...] = (0.45, 0.3, 0.15, 0.1),
) -> np.ndarray:
    """A sum of octaves, roughly in [0, 1)."""
    out = np.zeros((height, width), dtype=np.float32)
    for k, (c, g) in enumerate(zip(cells, gains)):
        out += g * value_noise(x0, y0, width, height, c, seed, k)
    return out / float(sum(gains))
