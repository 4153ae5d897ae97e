"""Dense lane targets per training sample (``data.dense_targets.rasterise_lanes``, computed for every satellite sample
in the loader, which runs in the training process's CPU budget with ``num_workers = 0``): its nearest-segment search
as x / y planes of [cells, segments] (``nearest_segment``, what ships) against the [cells, segments, 2] broadcast it
replaced (the baseline, swapped into the same function and measured in the same run), on the real lane graphs of
the AV2 SD++ sample's frames, at smart_small's dense grid (62 × 31) and smart_paper's (125 × 62).

    python benchmarks/bench_dense_targets.py [--frames 40] [--repeats 3]

One CPU thread (the ablation's protocol). Both are checked equal, bit for bit, before they are timed.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from smartdata.av2.frames import SamplingConfig, sample_frames  # noqa: E402
from smartdata.av2.hd_map import HDMap  # noqa: E402
from smartdata.av2.inputs import discover_inputs  # noqa: E402
from smartdata.av2.lane_graph import lane_graph_for_frame  # noqa: E402
from smartmodel.data import dense_targets  # noqa: E402
from smartmodel.data.dense_targets import rasterise_lanes  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
AV2_SDPP = ROOT.parent / "shared" / "data" / "av2_sdplusplus"


def broadcast_nearest(centres: np.ndarray, a: np.ndarray, ab: np.ndarray, length2: np.ndarray):
    """The replaced ``nearest_segment``: nearest points as one [N, S, 2] array, distances by axis sums."""
    n = len(centres)
    t = np.clip(((centres[:, None, :] - a[None]) * ab[None]).sum(-1) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    d2 = ((nearest - centres[:, None, :]) ** 2).sum(-1)
    k = d2.argmin(axis=1)
    return np.sqrt(d2[np.arange(n), k]), k, nearest[np.arange(n), k] - centres


def rasterise_with_baseline(lanes_m: np.ndarray, h: int, w: int) -> dict:
    """``rasterise_lanes`` as it was: the same function with the replaced nearest-segment search."""
    shipped = dense_targets.nearest_segment
    dense_targets.nearest_segment = broadcast_nearest
    try:
        return rasterise_lanes(lanes_m, h, w)
    finally:
        dense_targets.nearest_segment = shipped


def real_lane_sets(frames: int) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for item in discover_inputs(AV2_SDPP):
        hd_map = HDMap.from_json_file(item.map_path)
        for f in sample_frames(item, SamplingConfig(0.5), hd_map):
            g = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id)
            if g.lanes:
                out.append(np.stack([lane.points for lane in g.lanes]))
            if len(out) == frames:
                return out
    return out


def ms_per_sample(fn, lane_sets: list[np.ndarray], h: int, w: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for lanes in lane_sets:
            fn(lanes, h, w)
        best = min(best, (time.perf_counter() - t0) / len(lane_sets))
    return best * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    lane_sets = real_lane_sets(args.frames)
    lanes_a_frame = np.mean([len(s) for s in lane_sets])
    print(f"{len(lane_sets)} real frames of {AV2_SDPP.name}, {lanes_a_frame:.1f} lanes a frame, one thread")
    for name, (h, w) in {"smart_small 62 x 31": (62, 31), "smart_paper 125 x 62": (125, 62)}.items():
        for lanes in lane_sets:
            new, old = rasterise_lanes(lanes, h, w), rasterise_with_baseline(lanes, h, w)
            for key in old:
                if not np.array_equal(new[key], old[key]):
                    raise SystemExit(f"{name}: {key} differs from the baseline")
        fast = ms_per_sample(rasterise_lanes, lane_sets, h, w, args.repeats)
        base = ms_per_sample(rasterise_with_baseline, lane_sets, h, w, args.repeats)
        print(f"{name}: {fast:.2f} ms a sample (baseline {base:.2f} ms): {base / fast:.2f}x, targets identical")


if __name__ == "__main__":
    main()
