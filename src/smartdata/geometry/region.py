"""The ego region of interest: x ∈ [−50, 50] m (forward), y ∈ [−25, 25] m (left), after OpenLane-V2."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EgoRegion:
    """An axis-aligned box in the ego frame, metres."""

    x_min_m: float = -50.0
    x_max_m: float = 50.0
    y_min_m: float = -25.0
    y_max_m: float = 25.0

    def __post_init__(self) -> None:
        if not (self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m):
            raise ValueError(f"empty region {self}")

    @property
    def length_m(self) -> float:
        return self.x_max_m - self.x_min_m

    @property
    def width_m(self) -> float:
        return self.y_max_m - self.y_min_m

    def expanded(self, margin_m: float) -> "EgoRegion":
        return EgoRegion(
            self.x_min_m - margin_m, self.x_max_m + margin_m, self.y_min_m - margin_m, self.y_max_m + margin_m
        )

    def corners_xy(self) -> list[tuple[float, float]]:
        """Corners counter-clockwise from front-left: (x_max, y_max), (x_min, y_max), (x_min, y_min), (x_max, y_min)."""
        return [
            (self.x_max_m, self.y_max_m),
            (self.x_min_m, self.y_max_m),
            (self.x_min_m, self.y_min_m),
            (self.x_max_m, self.y_min_m),
        ]


DEFAULT_REGION = EgoRegion()
