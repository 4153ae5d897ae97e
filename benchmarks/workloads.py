"""Seeded synthetic workloads shared by the benchmarks."""

from __future__ import annotations

import numpy as np


def random_lane(rng: np.random.Generator, num_points: int = 11) -> np.ndarray:
    """A smooth lane of 10–40 m inside the 100 m × 50 m region, 11 points."""
    start = rng.uniform([-45, -22], [45, 22])
    heading = rng.uniform(-np.pi, np.pi)
    length = rng.uniform(10, 40)
    curv = rng.normal(0, 0.02)
    s = np.linspace(0, length, num_points)
    th = heading + curv * s
    xy = start + np.stack([np.cumsum(np.cos(th)) * (s[1] - s[0]), np.cumsum(np.sin(th)) * (s[1] - s[0])], axis=1)
    xy = np.clip(xy, [-50, -25], [50, 25])
    z = rng.normal(0, 0.2) + 0.01 * s
    return np.concatenate([xy, z[:, None]], axis=1).astype(np.float32)


def evaluation_workload(num_frames: int = 1000, gt_per_frame: int = 40, pred_per_frame: int = 100, seed: int = 0):
    """``(gt, pred)`` dicts in the evaluator's JSON form: noisy copies of most GT lanes plus false positives."""
    rng = np.random.default_rng(seed)
    gt, pred = {}, {}
    for f in range(num_frames):
        key = f"val/{f // 50:05d}/{315_900_000_000_000_000 + f}"
        g = [random_lane(rng) for _ in range(gt_per_frame)]
        adj = (rng.random((gt_per_frame, gt_per_frame)) < 0.05).astype(int)
        np.fill_diagonal(adj, 0)
        lanes = []
        copies = rng.permutation(gt_per_frame)[: int(gt_per_frame * 0.85)]
        for i in copies:
            lanes.append(g[i] + rng.normal(0, rng.uniform(0.1, 1.5), size=g[i].shape).astype(np.float32))
        while len(lanes) < pred_per_frame:
            lanes.append(random_lane(rng))
        m = len(lanes)
        topo = rng.random((m, m)).astype(np.float32)
        gt[key] = {"lane_centerline": [{"id": i, "points": p.tolist()} for i, p in enumerate(g)], "topology_lclc": adj.tolist()}
        pred[key] = {
            "lane_centerline": [{"id": i, "points": p.tolist(), "confidence": float(c)} for i, (p, c) in enumerate(zip(lanes, rng.random(m)))],
            "topology_lclc": topo.tolist(),
        }
    return gt, pred
