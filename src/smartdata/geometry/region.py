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

    @property
    def half_extent_m(self) -> tuple[float, float]:
        """(x, y) half-extents of a region centred on the ego; raises for an off-centre region."""
        if self.x_min_m != -self.x_max_m or self.y_min_m != -self.y_max_m:
            raise ValueError(f"region {self} is not centred on the ego")
        return (self.x_max_m, self.y_max_m)

    @property
    def footprint_radius_m(self) -> float:
        """Radius of the smallest ego-centred circle holding the region (its corner distance), whatever the heading."""
        return float(max(abs(x) ** 2 + abs(y) ** 2 for x, y in self.corners_xy()) ** 0.5)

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

# Lane points are normalised to [0, 1] over the region plus this margin (so points on the region's edge stay
# reachable by a sigmoid head), with z in [-Z_HALF_RANGE_M, Z_HALF_RANGE_M].
POINT_NORM_MARGIN_M = 5.0
Z_HALF_RANGE_M = 5.0
