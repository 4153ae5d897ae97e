"""Each simulated world's imagery offset: the truth the renderer drew (``world.json``), the estimate of
``smartdata.registration`` (lane markings), and a darkness-based estimate for comparison (the GT centrelines over the
darkest asphalt), from the first FRAMES training frames.

    python -m experiments.diagnostics.imagery_offsets out/heldout/tune11 out/heldout/test101 [--frames 400]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from smartdata.registration.dataset_register import area_rows
from smartdata.registration.estimator import estimate_areas
from smartdata.registration.marking_correlation import read_at_city_offsets


def darkness_estimate(rows, max_shift_m: float = 3.0, step_m: float = 0.05, max_offset_m: float = 2.5):
    """The city offset that puts the GT centrelines on the darkest pixels (the first idea, biased by shadows)."""
    grid = np.arange(-max_offset_m, max_offset_m + 1e-9, step_m)
    east, north = np.meshgrid(grid, grid, indexing="ij")
    total = np.zeros_like(east)
    for row in rows:
        gray = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255
        res = float(row["sat_res_m_per_px"])
        mask = np.zeros_like(gray)
        for lane in np.asarray(row["lane_points"], np.float32).reshape(-1, 11, 3):
            px = np.stack([(25 - lane[:, 1]) / res, (50 - lane[:, 0]) / res], axis=1)
            cv2.polylines(mask, [np.round(px * 16).astype(np.int32)], False, 1.0, 1, cv2.LINE_AA, 4)
        if mask.sum() < 50:
            continue
        s = int(np.ceil(max_shift_m / res))
        corr = cv2.matchTemplate(cv2.copyMakeBorder(gray, s, s, s, s, cv2.BORDER_REPLICATE), mask, cv2.TM_CCORR)
        std = (corr - corr.mean()) / (corr.std() + 1e-9)
        total += read_at_city_offsets(std, res, float(row["city_heading_rad"]), east, north)
    i, j = np.unravel_index(int(np.argmin(total)), total.shape)
    return float(grid[i]), float(grid[j])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs="+", type=Path, help="world folders (world/, ds/) of experiments.worlds")
    ap.add_argument("--frames", type=int, default=400)
    args = ap.parse_args()
    for folder in args.folders:
        truth = json.loads((folder / "world" / "world.json").read_text())["imagery"]["georegistration_offset_m"]
        t0 = time.perf_counter()
        found = estimate_areas(area_rows(folder / "ds", "train", args.frames))
        took = time.perf_counter() - t0
        dark = darkness_estimate(area_rows(folder / "ds", "train", args.frames))
        for o in found:
            if o.east_m is None or o.north_m is None:
                print(f"{folder}: {o.city}: no offset ({o.reason})")
                continue
            err = float(np.hypot(o.east_m - truth[0], o.north_m - truth[1]))
            print(
                f"{folder}: truth ({truth[0]:+.3f}, {truth[1]:+.3f}) m; "
                f"markings ({o.east_m:+.2f}, {o.north_m:+.2f}) m, error {err:.2f} m, {o.n_frames} frames, "
                f"{took:.1f} s; "
                f"darkness ({dark[0]:+.2f}, {dark[1]:+.2f}) m"
            )


if __name__ == "__main__":
    main()
