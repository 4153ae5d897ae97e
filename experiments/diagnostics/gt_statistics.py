"""What the ground-truth lanes of a validation split look like: the figures that tell one world's layout from
another's when a model ranks differently on it (issue 29: on test101 SD only beats satellite only).

    python -m experiments.diagnostics.gt_statistics out/heldout/tune11/gt_val.json out/heldout/test101/gt_val.json

Per file (all frames pooled; ego frame, metres):
  frames, lanes_per_frame      how many lanes a frame holds
  lane_length_m                mean polyline length of a lane
  curved                       share of lanes whose largest distance to their end-to-end chord is over 1 m
  short                        share of lanes shorter than 10 m (at the crop's border, or short connectors)
  edges_per_lane               successor edges per lane (the topology TOP_ll scores)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smartdata.geometry.polyline import length_m
from smartmodel.evaluation.io import load_lane_sets

CURVED_M = 1.0
SHORT_M = 10.0


@dataclass(frozen=True)
class GtStatistics:
    frames: int
    lanes_per_frame: float
    lane_length_m: float
    curved: float
    short: float
    edges_per_lane: float


def chord_deviation_m(points_xy: np.ndarray) -> float:
    """Largest distance of a polyline's points ``[P, 2]`` to the segment joining its ends."""
    a, b = points_xy[0], points_xy[-1]
    ab = b - a
    length = float(np.linalg.norm(ab))
    if length < 1e-6:
        return float(np.linalg.norm(points_xy - a, axis=1).max())
    t = np.clip(((points_xy - a) @ ab) / length**2, 0.0, 1.0)
    return float(np.linalg.norm(points_xy - (a + t[:, None] * ab), axis=1).max())


def gt_statistics(path: Path) -> GtStatistics:
    lane_sets = load_lane_sets(path, is_gt=True)
    lengths_m: list[float] = []
    deviations_m: list[float] = []
    edges = 0
    for lane_set in lane_sets.values():
        for lane in lane_set.points:
            xy = np.asarray(lane)[:, :2].astype(np.float64)
            lengths_m.append(length_m(xy))
            deviations_m.append(chord_deviation_m(xy))
        edges += int(np.asarray(lane_set.topology_lclc).sum())
    n_lanes = max(len(lengths_m), 1)
    lengths = np.asarray(lengths_m)
    return GtStatistics(
        frames=len(lane_sets),
        lanes_per_frame=len(lengths_m) / max(len(lane_sets), 1),
        lane_length_m=float(lengths.mean()) if len(lengths) else 0.0,
        curved=float((np.asarray(deviations_m) > CURVED_M).mean()) if deviations_m else 0.0,
        short=float((lengths < SHORT_M).mean()) if len(lengths) else 0.0,
        edges_per_lane=edges / n_lanes,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gt", type=Path, nargs="+", help="ground-truth files (e.g. out/heldout/WORLD/gt_val.json)")
    args = ap.parse_args()
    print("file | frames | lanes/frame | lane length m | curved >1 m | short <10 m | edges/lane")
    for path in args.gt:
        s = gt_statistics(path)
        print(
            f"{path} | {s.frames} | {s.lanes_per_frame:.1f} | {s.lane_length_m:.1f} | {s.curved:.2f} | "
            f"{s.short:.2f} | {s.edges_per_lane:.2f}"
        )


if __name__ == "__main__":
    main()
