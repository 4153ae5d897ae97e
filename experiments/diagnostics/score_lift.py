"""How much a run's lane scores add to the tracing (issue 13): on training frames, the lanes of the traced query
slots (``out["query_source"]`` = traced), their precision within 1 / 2 / 3 m of a GT lane (relaxed Fréchet distance, as
DET_l measures it, nearest GT lane, no one-to-one matching), and the precision of their best-ranked 20 % when ranked by
the tracing's own confidence (the proposal's, before the decoder) and by the decoder's score. A decoder whose score
learned to rank lifts the second figure well above the first; the collapsed SD + satellite run of world 11 seed 2 did
not. Also the share of SD-proposal / traced / free slots among the 500 best-scored lanes.

    python -m experiments.diagnostics.score_lift out/heldout/run_both_s0 out/heldout/tune11/ds [--frames 200]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

import smartmodel.model.smart as smart_model
from smartmodel.data.batch_stream import inference_loader
from smartmodel.data.point_norm import denormalise_points
from smartmodel.data.shard_index import RowGroupIndex
from smartmodel.evaluation.distance import relaxed_distances
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.inference.model_outputs import batched_outputs, target_lane_sets
from smartmodel.model.smart import QUERY_SD, QUERY_SOURCES, QUERY_TRACED
from smartmodel.train.checkpoint import load_model


def nearest_gt_m(gt: LaneSet, fid: str, points_m: np.ndarray) -> np.ndarray:
    """Relaxed Fréchet distance of each lane to its nearest GT lane (inf beyond 3 m or without GT)."""
    pred = LaneSet.from_arrays(fid, points_m, np.zeros((len(points_m),) * 2), np.ones(len(points_m)))
    d = relaxed_distances([(gt, pred)])[0]
    return d.min(0) if d.shape[0] else np.full(len(points_m), np.inf)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("data", type=Path)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--split", default="train")
    args = ap.parse_args()
    torch.set_num_threads(1)
    dev = torch.device("cpu")
    model, mcfg, _ = load_model(args.run, dev)
    seen: dict = {}
    real = smart_model.traced_proposals

    def keep_traced(*a, **kw):  # the traced proposals of the batch, with their confidence, before the decoder
        seen["traced"] = real(*a, **kw)
        return seen["traced"]

    smart_model.traced_proposals = keep_traced
    ids = RowGroupIndex.build(args.data, args.split, None).frame_ids()
    chosen = set(ids[:: max(1, len(ids) // args.frames)][: args.frames])
    loader, _ = inference_loader(args.data, args.split, None, mcfg, 8, 0, frame_ids=chosen)
    n_sd, n_sat = model.decoder.num_sd, model.decoder.num_sat
    dist, source, logit, conf = [], [], [], []
    for batch, out in batched_outputs(model, loader, dev):
        gts = target_lane_sets(batch)
        points = denormalise_points(out["pred_points"]).numpy()
        for b, fid in enumerate(batch["frame_ids"]):
            dist.append(nearest_gt_m(gts[fid], fid, points[b]))
            source.append(out["query_source"][b].numpy())
            logit.append(out["pred_logits"][b].numpy())
            slot_conf = np.zeros(len(logit[-1]), np.float32)
            if n_sat:
                slot_conf[n_sd : n_sd + n_sat] = seen["traced"]["proposal_conf"][b].numpy()
            conf.append(slot_conf)
    dist, source, logit, conf = map(np.concatenate, (dist, source, logit, conf))
    print(f"{args.run}: {len(chosen)} {args.split} frames, {len(dist)} queries")
    traced = source == QUERY_TRACED
    if traced.any():
        d, c, s = dist[traced], conf[traced], logit[traced]
        p = " / ".join(f"{np.mean(d < t):.2f}" for t in (1, 2, 3))
        top_conf, top_score = c >= np.quantile(c, 0.8), s >= np.quantile(s, 0.8)
        print(f"traced slots: {traced.sum()} lanes, precision at 1 / 2 / 3 m {p}")
        print(
            f"best 20 % by the tracing's confidence: precision at 1 m {np.mean(d[top_conf] < 1):.2f}; "
            f"by the decoder's score: {np.mean(d[top_score] < 1):.2f}"
        )
    best = np.argsort(-logit, kind="stable")[:500]
    shares = ", ".join(f"{name} {np.mean(source[best] == i):.2f}" for i, name in enumerate(QUERY_SOURCES))
    print(f"500 best-scored lanes: {shares}; precision at 1 m {np.mean(dist[best] < 1):.2f}")
    if (source == QUERY_SD).any():
        print(f"SD-proposal slots: precision at 1 m {np.mean(dist[source == QUERY_SD] < 1):.2f}")


if __name__ == "__main__":
    main()
