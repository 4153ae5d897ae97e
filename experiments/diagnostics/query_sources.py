"""Where a run's lanes come from (issue 29): on a world's validation frames, the share of GT lanes that lie within
1 / 2 / 3 m (relaxed Fréchet distance, as DET_l measures it) of some lane of each query source (free, SD proposal,
traced), of the traced proposals themselves before the decoder (all of them, and the first 36: the slots SD +
satellite has room for in ``smart_small``), and the lanes' precision at 1 m by source (a greedy one-to-one matching
by score, as the AP at 1 m counts them; lanes scored below 0.05 left out). Then DET_l / TOP_ll of the run's outputs
(the checkpoint's own [predict] settings) with the SD-proposal lanes' scores × f: a source whose lanes are false
positives lifts DET_l as f falls.

    python -m experiments.diagnostics.query_sources out/heldout/run_both_fast_targets_s0 out/heldout/tune13/ds \
        [--frames 150] [--sd-score-factors 1 0.5 0]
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
from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.inference.model_outputs import batched_outputs, prediction_lane_sets, target_lane_sets
from smartmodel.inference.topology_calibration import run_threshold
from smartmodel.model.postprocess.junction_connectors import ConnectorSettings
from smartmodel.model.smart import QUERY_SD, QUERY_SOURCES
from smartmodel.train.checkpoint import load_run

THRESHOLDS_M = (1.0, 2.0, 3.0)
SLOTS_BESIDE_SD = 36  # smart_small: 100 queries − 64 SD proposal slots
MIN_SCORE = 0.05


def within(d_gt_by_lane: np.ndarray) -> np.ndarray:
    """[3] GT lanes within each threshold of one of the lanes (columns of ``d_gt_by_lane`` [G, L])."""
    if d_gt_by_lane.shape[1] == 0:
        return np.zeros(len(THRESHOLDS_M), np.int64)
    nearest = d_gt_by_lane.min(1)
    return np.array([(nearest < t).sum() for t in THRESHOLDS_M])


def greedy_tp_1m(d: np.ndarray, score: np.ndarray) -> np.ndarray:
    """[Q] bool: lane q matched one-to-one to a GT lane within 1 m, taken by descending score (unscored: False)."""
    used, tp = np.zeros(d.shape[0], bool), np.zeros(d.shape[1], bool)
    for q in np.argsort(-score, kind="stable"):
        if score[q] < MIN_SCORE:
            break
        g = np.flatnonzero(~used & (d[:, q] < 1.0))
        if len(g):
            used[g[np.argmin(d[g, q])]] = tp[q] = True
    return tp


def lanes(fid: str, points_m: np.ndarray) -> LaneSet:
    return LaneSet.from_arrays(fid, points_m, np.zeros((len(points_m),) * 2), np.ones(len(points_m)))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m experiments.diagnostics.query_sources", description=__doc__)
    ap.add_argument("run", type=Path)
    ap.add_argument("data", type=Path, help="a dataset folder with a val split")
    ap.add_argument("--frames", type=int, default=150, help="validation frames, evenly spaced in frame-id order")
    ap.add_argument("--sd-score-factors", type=float, nargs="*", default=[1.0, 0.5, 0.0])
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    run = load_run(args.run, torch.device("cpu"))
    model, mcfg, pcfg = run.model, run.config, run.predict
    seen: dict = {}
    real = smart_model.traced_proposals

    def keep_traced(*a: object, **kw: object) -> dict:  # the traced proposals of the batch, before the decoder
        seen["traced"] = real(*a, **kw)
        return seen["traced"]

    smart_model.traced_proposals = keep_traced
    ids = RowGroupIndex.build(args.data, "val", None).frame_ids()
    chosen = set(ids[:: max(1, len(ids) // args.frames)][: args.frames])
    loader, _ = inference_loader(args.data, "val", None, mcfg, 8, 0, frame_ids=chosen)
    threshold = run_threshold(args.run, pcfg)
    connectors = ConnectorSettings() if pcfg.junction_connectors else None
    n_gt, cover = 0, np.zeros((len(QUERY_SOURCES) + 3, len(THRESHOLDS_M)), np.int64)  # sources, any, raw, raw first 36
    kept, tps = np.zeros(len(QUERY_SOURCES), np.int64), np.zeros(len(QUERY_SOURCES), np.int64)
    gt_all: dict = {}
    pred_by_factor: dict[float, dict] = {f: {} for f in args.sd_score_factors}
    for batch, out in batched_outputs(model, loader, torch.device("cpu")):
        gts = target_lane_sets(batch)
        gt_all.update(gts)
        points = denormalise_points(out["pred_points"]).numpy()
        for b, fid in enumerate(batch["frame_ids"]):
            d = relaxed_distances([(gts[fid], lanes(fid, points[b]))])[0]  # [G, Q]
            if d.shape[0] == 0:
                continue
            n_gt += d.shape[0]
            source = out["query_source"][b].numpy()
            score = torch.sigmoid(out["pred_logits"][b]).numpy()
            for s in range(len(QUERY_SOURCES)):
                cover[s] += within(d[:, source == s])
            cover[len(QUERY_SOURCES)] += within(d)
            if "traced" in seen:
                mask = seen["traced"]["proposal_mask"][b].numpy()
                raw = denormalise_points(seen["traced"]["proposals"][b]).numpy()[mask]
                d_raw = relaxed_distances([(gts[fid], lanes(fid, raw))])[0] if len(raw) else np.zeros((len(d), 0))
                cover[len(QUERY_SOURCES) + 1] += within(d_raw)
                cover[len(QUERY_SOURCES) + 2] += within(d_raw[:, :SLOTS_BESIDE_SD])
            tp = greedy_tp_1m(d, score)
            for s in range(len(QUERY_SOURCES)):
                on = (source == s) & (score >= MIN_SCORE)
                kept[s] += on.sum()
                tps[s] += (tp & on).sum()
        for f in args.sd_score_factors:
            p = torch.sigmoid(out["pred_logits"])
            p = torch.where(out["query_source"] == QUERY_SD, p * f, p).clamp(1e-6, 1 - 1e-6)
            scaled = dict(out, pred_logits=torch.logit(p))
            pred_by_factor[f].update(
                prediction_lane_sets(scaled, batch["frame_ids"], threshold, connectors, pcfg.border_snap_m)
            )
    print(f"{args.run.name} on {args.data}: {len(chosen)} val frames, {n_gt} GT lanes")
    names = [*QUERY_SOURCES, "any source", "traced proposals", f"first {SLOTS_BESIDE_SD} traced"]
    for name, row in zip(names, cover):
        if row.any():
            shares = " / ".join(f"{v / n_gt:.3f}" for v in row)
            print(f"  GT lanes within 1 / 2 / 3 m of a lane of {name:>18}: {shares}")
    for s, name in enumerate(QUERY_SOURCES):
        if kept[s]:
            precision = tps[s] / kept[s]
            print(f"  {name:>8} lanes scored ≥ {MIN_SCORE}: {kept[s]}, matched within 1 m {tps[s]} ({precision:.3f})")
    for f, pred in pred_by_factor.items():
        r = evaluate(gt_all, pred)
        print(f"  SD-proposal lanes' scores × {f:g}: DET_l {r.DET_l:.4f}  TOP_ll {r.TOP_ll:.4f}")


if __name__ == "__main__":
    main()
