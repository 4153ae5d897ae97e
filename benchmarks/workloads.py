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
        gt[key] = {
            "lane_centerline": [{"id": i, "points": p.tolist()} for i, p in enumerate(g)],
            "topology_lclc": adj.tolist(),
        }
        pred[key] = {
            "lane_centerline": [
                {"id": i, "points": p.tolist(), "confidence": float(c)}
                for i, (p, c) in enumerate(zip(lanes, rng.random(m)))
            ],
            "topology_lclc": topo.tolist(),
        }
    return gt, pred


# --- intersection workload: what a user of `smart eval` sees --------------------------------------------------------

LANE_WIDTH_M = 3.5


def _resample(poly: np.ndarray, num_points: int = 11) -> np.ndarray:
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], num_points)
    return np.stack([np.interp(t, s, poly[:, k]) for k in range(poly.shape[1])], axis=1)


def _arc(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float, n: int = 30) -> np.ndarray:
    """A cubic Hermite curve from p0 (heading h0) to p1 (heading h1): an intersection connector."""
    t = np.linspace(0, 1, n)[:, None]
    scale = np.linalg.norm(p1 - p0)
    m0, m1 = scale * np.array([np.cos(h0), np.sin(h0)]), scale * np.array([np.cos(h1), np.sin(h1)])
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1


def intersection_lanes(rng: np.random.Generator) -> tuple[list[np.ndarray], np.ndarray]:
    """One intersection's lane graph, ego frame: 3 or 4 arms, 2 lanes each way, approach and exit lanes in 2 segments,
    straight / left / right connectors. Lanes start where their predecessors end. ``(lanes [11, 3], adj)``."""
    centre = rng.uniform([-20, -8], [20, 8])
    rot = rng.uniform(-0.3, 0.3)
    arms = [a for a in range(4) if not (a == 3 and rng.random() < 0.4)]
    box_m, arm_m = 8.0, 36.0
    polys: list[np.ndarray] = []
    succ: list[tuple[int, int]] = []
    ends_in: dict[tuple[int, int], int] = {}  # (arm, lane) → index of the segment ending at the box
    starts_out: dict[tuple[int, int], int] = {}
    for a in arms:
        h = rot + a * np.pi / 2  # direction from the centre out along the arm
        out_dir, left = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
        for lane in range(2):
            off = (lane + 0.5) * LANE_WIDTH_M
            # outgoing lane (right of the arm's outward direction): from the box edge outwards
            p0 = centre + out_dir * box_m - left * off
            starts_out[(a, lane)] = len(polys)
            polys.append(np.stack([p0, p0 + out_dir * arm_m / 2]))
            polys.append(np.stack([p0 + out_dir * arm_m / 2, p0 + out_dir * arm_m]))
            succ.append((len(polys) - 2, len(polys) - 1))
            # incoming lane (left side), two segments: far → mid → box edge
            far, mid = (
                centre + out_dir * (box_m + arm_m) + left * off,
                centre + out_dir * (box_m + arm_m / 2) + left * off,
            )
            edge = centre + out_dir * box_m + left * off
            polys.append(np.stack([far, mid]))
            polys.append(np.stack([mid, edge]))
            succ.append((len(polys) - 2, len(polys) - 1))
            ends_in[(a, lane)] = len(polys) - 1
    for a in arms:
        h_in = rot + a * np.pi / 2 + np.pi  # travel heading of an incoming lane
        for lane in range(2):
            i = ends_in[(a, lane)]
            turns = [(a + 2) % 4]  # straight
            turns += [(a + 1) % 4] if lane == 1 else [(a + 3) % 4]  # left from the inner lane, right from the outer
            for b in turns:
                if b not in arms:
                    continue
                j = starts_out[(b, lane)]
                p0, p1 = polys[i][-1], polys[j][0]
                h_out = rot + b * np.pi / 2
                polys.append(_arc(p0, h_in, p1, h_out))
                succ += [(i, len(polys) - 1), (len(polys) - 1, j)]
    lanes = []
    for p in polys:
        xy = _resample(p if len(p) > 2 else np.linspace(p[0], p[1], 20))
        z = rng.normal(0, 0.1) + 0.002 * xy[:, 0]
        lanes.append(np.concatenate([xy, z[:, None]], axis=1).astype(np.float32))
    adj = np.zeros((len(lanes), len(lanes)), dtype=int)
    for i, j in succ:
        adj[i, j] = 1
    return lanes, adj


def _round_prediction(lanes: list[np.ndarray], conf: np.ndarray, topo: np.ndarray) -> dict:
    """The JSON form `smart predict` writes (points to 1 mm, topology to 1e-4, as model.postprocess rounds)."""
    return {
        "lane_centerline": [
            {"id": i, "points": np.round(p.astype(np.float64), 3).tolist(), "confidence": float(c)}
            for i, (p, c) in enumerate(zip(lanes, conf))
        ],
        "topology_lclc": np.round(topo.astype(np.float64), 4).tolist(),
    }


def intersection_workload(num_frames: int = 1000, pred_per_frame: int = 100, seed: int = 0):
    """``(gt, pred)`` in the evaluator's JSON form, built from intersection lane networks: lanes start where others
    end; every GT lane has a prediction 0–3 m off (shifted sideways and noisy), a third get a near-duplicate, the rest
    are copies of GT lanes shifted by a lane width (the neighbouring lane) or reversed."""
    rng = np.random.default_rng(seed)
    gt, pred = {}, {}
    for f in range(num_frames):
        key = f"val/{f // 50:05d}/{315_900_000_000_000_000 + f}"
        g, adj = intersection_lanes(rng)
        n = len(g)
        lanes, src = [], []
        for i in range(n):
            copies = 2 if rng.random() < 0.33 else 1
            for _ in range(copies):
                d = g[i][-1, :2] - g[i][0, :2]
                normal = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-6)
                shift = rng.uniform(0, 3.0) * normal * rng.choice([-1, 1])
                noisy = g[i] + rng.normal(0, 0.15, size=g[i].shape).astype(np.float32)
                noisy[:, :2] += shift.astype(np.float32)
                lanes.append(noisy)
                src.append(i)
        while len(lanes) < pred_per_frame:
            i = int(rng.integers(n))
            d = g[i][-1, :2] - g[i][0, :2]
            normal = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-6)
            fake = g[i].copy()
            if rng.random() < 0.2:
                fake = fake[::-1].copy()
            else:
                fake[:, :2] += (LANE_WIDTH_M * rng.uniform(0.8, 1.2) * normal * rng.choice([-1, 1])).astype(np.float32)
            lanes.append(fake + rng.normal(0, 0.3, size=fake.shape).astype(np.float32))
            src.append(-1)
        lanes, src = lanes[:pred_per_frame], np.array(src[:pred_per_frame])
        m = len(lanes)
        conf = np.where(src >= 0, rng.uniform(0.3, 1.0, m), rng.uniform(0.0, 0.6, m))
        topo = rng.random((m, m)) * 0.4
        true_edge = (src[:, None] >= 0) & (src[None, :] >= 0) & (adj[np.maximum(src, 0)][:, np.maximum(src, 0)] > 0)
        topo[true_edge] = rng.uniform(0.4, 1.0, int(true_edge.sum()))
        gt[key] = {
            "lane_centerline": [{"id": i, "points": p.tolist()} for i, p in enumerate(g)],
            "topology_lclc": adj.tolist(),
        }
        pred[key] = _round_prediction(lanes, conf, topo)
    return gt, pred
