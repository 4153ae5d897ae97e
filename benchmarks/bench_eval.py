"""Benchmark: OpenLane-V2 DET_l / TOP_ll on a seeded 1,000-frame workload (40 GT, 100 predictions a frame).

Baseline, measured in the same run: a straightforward per-pair implementation in the devkit's style
(Chamfer pre-filter, then a Python-loop discrete Fréchet per pair, a Python greedy matcher). It is run on
a subset of frames and scaled linearly to the full workload (its cost is linear in frames); the subset's
metrics are checked to agree with ours.

    .venv/bin/python benchmarks/bench_eval.py [--frames 1000] [--baseline-frames 10]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from smartmodel.evaluation.det import average_precision, mean_float32  # noqa: E402
from smartmodel.evaluation.evaluate import evaluate  # noqa: E402
from smartmodel.evaluation.frechet import frechet_pair  # noqa: E402
from smartmodel.evaluation.io import lane_sets_from_mapping  # noqa: E402
from smartmodel.evaluation.top import frame_vertex_aps  # noqa: E402
from workloads import evaluation_workload  # noqa: E402


def baseline_det_top(gt_sets, pred_sets):
    """Per-pair reference: Chamfer pre-filter + Python Fréchet for every pair, Python greedy matching."""
    keys = list(gt_sets)
    aps, vertex_all = [], []
    for tau in (1.0, 2.0, 3.0):
        confs, tps, vertex = [], [], []
        for k in keys:
            g, p = gt_sets[k], pred_sets[k]
            n, m = len(g), len(p)
            dist = np.full((n, m), 1024.0)
            for i in range(n):
                gi = g.points[i].astype(np.float64)
                r = max(0.5, 1 - 0.005 * float(np.min(np.linalg.norm(g.points[i], axis=1))))
                for j in range(m):
                    pj = p.points[j].astype(np.float64)
                    dd = np.linalg.norm(gi[:, None] - pj[None], axis=-1)
                    chamfer = 0.5 * (dd.min(0).mean() + dd.min(1).mean()) * r
                    if chamfer < 3.0:
                        dist[i, j] = frechet_pair(gi, pj) * r
            order = sorted(range(m), key=lambda j: -p.confidence[j])
            taken, matched = set(), [-1] * m
            for j in order:
                i = int(np.argmin(dist[:, j])) if n else -1
                if n and dist[i, j] < tau and i not in taken:
                    taken.add(i)
                    matched[j] = i
            confs.extend(p.confidence.tolist())
            tps.extend(x >= 0 for x in matched)
            if n:
                mg = np.full(n, -1)
                for j, i in enumerate(matched):
                    if i >= 0:
                        mg[i] = j
                vertex.append(frame_vertex_aps(g.topology_lclc, p.topology_lclc, mg))
        aps.append(average_precision(np.array(confs), np.array(tps), sum(len(gt_sets[k]) for k in keys)))
        vertex_all.append(np.concatenate(vertex))
    return float(mean_float32(aps)), float(np.concatenate(vertex_all).mean())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--baseline-frames", type=int, default=10)
    args = ap.parse_args()
    gt_json, pred_json = evaluation_workload(args.frames)
    gt = lane_sets_from_mapping(gt_json, True, "workload")
    pred = lane_sets_from_mapping(pred_json, False, "workload")

    t0 = time.perf_counter()
    res = evaluate(gt, pred)
    ours_s = time.perf_counter() - t0

    sub = list(gt)[: args.baseline_frames]
    t0 = time.perf_counter()
    b_det, b_top = baseline_det_top({k: gt[k] for k in sub}, {k: pred[k] for k in sub})
    base_sub_s = time.perf_counter() - t0
    check = evaluate({k: gt[k] for k in sub}, {k: pred[k] for k in sub})
    assert abs(check.DET_l - b_det) < 1e-6 and abs(check.TOP_ll - b_top) < 1e-6, (
        check.DET_l,
        b_det,
        check.TOP_ll,
        b_top,
    )
    base_full_s = base_sub_s * args.frames / len(sub)

    print(f"workload: {args.frames} frames, {res.n_gt} GT lanes, {res.n_pred} predictions (seed 0)")
    print(f"ours:     {ours_s:.2f} s  (DET_l {res.DET_l:.4f}, TOP_ll {res.TOP_ll:.4f})")
    print(
        f"baseline: {base_sub_s:.2f} s on {len(sub)} frames -> {base_full_s:.1f} s projected for {args.frames} "
        "(metrics agree on the subset)"
    )
    print(
        f"speed-up vs per-pair baseline: {base_full_s / ours_s:.1f}x; "
        f"vs the devkit's ~90 s / 1000 frames: {90.0 * args.frames / 1000 / ours_s:.1f}x"
    )
    print(f"goal: < 3 s on one core -> {'met' if ours_s < 3.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
