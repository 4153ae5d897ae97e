"""How a trained run's direction map breaks the lanes traced in it (issue 13, ``[model] trace_axis``).

Runs a satellite model with traced proposals (``sat_proposals``) over the first ``--frames`` frames of a split and
keeps its dense maps. Reports:

* the share of GT lane cells (target heat > 0.5) whose predicted direction points backwards (cos < 0 against the
  lane's tangent) or turns by more than 60° (cos < 0.5: where the plain walk stops);
* DET_l / TOP_ll of the traced lanes alone (no decoder), traced the plain way, along the map's axis with the vote
  (``trace_axis``), and with the field's sign taken from the ground truth (an oracle: the best a sign fix can do);
* the run's own predictions on the same frames.

    python -m experiments.diagnostics.direction_map out/heldout/run_sat_s0 --data out/heldout/tune11/ds --frames 160
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

import smartmodel.model.smart as smart
from smartmodel.data.batch_stream import inference_loader
from smartmodel.data.dense_targets import rasterise_lanes
from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.inference.model_outputs import batched_outputs, prediction_lane_sets, target_lane_sets
from smartmodel.model.lane_tracing import TraceSettings, trace_lanes
from smartmodel.train.checkpoint import checkpoint_path, load_model

FIELDS = ("heat", "ends", "direction", "offset")


def captured_fields(run: Path, data: Path, split: str, frames: int, splits: Path | None = None):
    """(GT, the run's predictions, per-frame dense maps) on the first ``frames`` frames of ``split``."""
    model, mcfg, _ = load_model(checkpoint_path(run), torch.device("cpu"))
    if not mcfg.sat_proposals:
        raise SystemExit(f"{run}: this run has no traced proposals (sat_proposals = 0), so no fields to trace")
    calls = []
    real = smart.traced_proposals

    def keep(dense, k, **kw):
        calls.append({n: dense[n].detach().float().cpu().numpy() for n in FIELDS})
        return real(dense, k, **kw)

    smart.traced_proposals = keep
    try:
        loader, _ = inference_loader(data, split, splits, mcfg, batch_size=8, workers=0, limit=frames)
        gt, pred, fields = {}, {}, {}
        for batch, outs in batched_outputs(model, loader):
            gt.update(target_lane_sets(batch))
            pred.update(prediction_lane_sets(outs, batch["frame_ids"], 0.5))
            got = calls.pop()
            for i, fid in enumerate(batch["frame_ids"]):
                fields[fid] = {
                    "heat": 1 / (1 + np.exp(-got["heat"][i, 0])),
                    "ends": 1 / (1 + np.exp(-got["ends"][i, 0])),
                    "direction": got["direction"][i],
                    "offset": got["offset"][i],
                }
    finally:
        smart.traced_proposals = real
    return gt, pred, fields


def traced(fields: dict, settings: TraceSettings, sign_from: dict | None = None) -> dict:
    out = {}
    for fid, f in fields.items():
        direction = f["direction"]
        if sign_from is not None:  # the oracle: each cell's sign from the exact field
            s = np.sign((direction * sign_from[fid]["direction"]).sum(0))
            direction = direction * np.where(s == 0, 1.0, s)
        t = trace_lanes(f["heat"], f["ends"], direction, f["offset"], 11, settings)
        out[fid] = LaneSet.from_arrays(fid, t.points_m, t.topology, t.confidence.astype(np.float64))
    return out


def line(name: str, r) -> str:
    ap = "/".join(f"{r.DET_l_per_threshold[t]:.3f}" for t in ("1.0", "2.0", "3.0"))
    return f"{name}: DET_l {r.DET_l:.4f}  AP@1/2/3 m {ap}  TOP_ll {r.TOP_ll:.4f}  tp@3 m {r.tp_per_threshold['3.0']}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--frames", type=int, default=160)
    ap.add_argument("--splits", type=Path, help="a splits file other than DATA/splits.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    gt, pred, fields = captured_fields(args.run, args.data, args.split, args.frames, args.splits)
    exact = {}
    cos = []
    for fid, f in fields.items():
        h, w = f["heat"].shape
        exact[fid] = rasterise_lanes(np.asarray(gt[fid].points), h, w)
        on = exact[fid]["heat"] > 0.5
        d = f["direction"] / np.maximum(np.linalg.norm(f["direction"], axis=0, keepdims=True), 1e-6)
        cos.append((d * exact[fid]["direction"]).sum(0)[on])
    cos = np.concatenate(cos)
    print(
        f"{args.run} on {len(fields)} {args.split} frames: {len(cos)} lane cells, direction backwards (cos < 0) "
        f"{(cos < 0).mean():.1%}, turned by more than 60° (cos < 0.5) {(cos < 0.5).mean():.1%}"
    )
    print(line("the run's predictions", evaluate(gt, pred)))
    print(line("traced lanes, plain walk", evaluate(gt, traced(fields, TraceSettings()))))
    print(line("traced lanes, axis walk + vote", evaluate(gt, traced(fields, TraceSettings(axis_walk=True)))))
    print(line("traced lanes, sign from the GT (oracle)", evaluate(gt, traced(fields, TraceSettings(), exact))))


if __name__ == "__main__":
    main()
