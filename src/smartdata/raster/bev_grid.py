"""The BEV raster convention (DESIGN.md): array (H, W), H along x, W along y.

Row 0 is the front (x = x_max), column 0 the left (y = y_max). Pixel centre (r, c) ↔
x = x_max − (r + ½)·res, y = y_max − (c + ½)·res. Default satellite crop: 500 × 250 px at 0.2 m/px.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..errors import ConfigError
from ..geometry.region import DEFAULT_REGION, EgoRegion


@dataclass(frozen=True)
class BEVGrid:
    res_m_per_px: float = 0.2
    region: EgoRegion = DEFAULT_REGION

    def __post_init__(self) -> None:
        if not self.res_m_per_px > 0:
            raise ConfigError(f"res_m_per_px must be > 0, got {self.res_m_per_px}")
        for extent in (self.region.length_m, self.region.width_m):
            if abs(extent / self.res_m_per_px - round(extent / self.res_m_per_px)) > 1e-6:
                raise ConfigError(f"res_m_per_px {self.res_m_per_px} does not divide the region ({extent} m)")

    @property
    def height_px(self) -> int:
        return int(round(self.region.length_m / self.res_m_per_px))

    @property
    def width_px(self) -> int:
        return int(round(self.region.width_m / self.res_m_per_px))

    def pixel_to_ego(self, r: npt.ArrayLike, c: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Ego (x, y) of pixel index (r, c); integer indices give pixel centres."""
        ra = np.asarray(r, dtype=np.float64)
        ca = np.asarray(c, dtype=np.float64)
        return self.region.x_max_m - (ra + 0.5) * self.res_m_per_px, self.region.y_max_m - (
            ca + 0.5
        ) * self.res_m_per_px

    def ego_to_pixel(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel index (r, c) of ego (x, y): the pixel containing it is (floor(r + ½), floor(c + ½))."""
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        return (self.region.x_max_m - xa) / self.res_m_per_px - 0.5, (
            self.region.y_max_m - ya
        ) / self.res_m_per_px - 0.5
