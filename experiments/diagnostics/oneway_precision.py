"""Where a model's best-scored lanes go wrong by the kind of road under them: one-way roads, two-way roads, turns.

Every GT lane of a validation split is given a kind from the frame's own lanes: ``turn`` if its heading changes by more
than TURN_DEG along it; ``two_way`` if its middle points have a lane running the opposite way beside them
(OPPOSITE_M lateral, heading cosine below -OPPOSITE_COS; the widest simulated road, 4 + 4 lanes and a median, is
about 32 m wide, and parallel streets lie 90 m or more apart); else ``one_way`` (a road whose opposite lane lies
outside the crop counts here too). Of the N/2 best-scored predictions of the world (all frames pooled, as DET_l's AP
ranks them; N the GT lanes), each hit at 3 m takes the kind of the GT lane it matched and each miss the kind of the GT
lane nearest to it (mean point distance, either direction) if within NEAR_M, else ``off``. Per kind: the share of the GT
lanes, the share of the N/2 best predictions, and their precision at 3 m; the misses near a one-way lane that run along
it backwards (REVERSED_M) and those beside it (the road drawn as two-way); then DET_l of the frames with a one-way lane
and of those without, each set evaluated alone. ``--worlds-facts`` prints instead, per world, what its road network
(``smartdata.sim.road_network``, rebuilt from world.json's seed and size) and its training split hold.

    python -m experiments.diagnostics.oneway_precision out/heldout sat_s0 tune11 test101 ...

reads OUT/<world>/gt_val.json and OUT/<world>/pred_<ROW_SEED>.json (issue 29: why satellite only trails on test101).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.io import load_lane_sets

from .precision_at_gt_count import REVERSED_MARGIN_M, det_of_frames, lane_points_xy, top_ranked

KINDS = ("one_way", "two_way", "turn", "off")
TURN_DEG = 30.0
OPPOSITE_M = (1.5, 35.0)
OPPOSITE_COS = 0.8
NEAR_M = 5.0
REVERSED_M = 1.5  # a miss whose mean distance to the lane walked backwards is below this (and REVERSED_MARGIN_M
# below its distance forwards)


@dataclass(frozen=True)
class KindFigures:
    gt_share: float  # of the world's GT lanes (nan for "off")
    top_share: float  # of the N/2 best-scored predictions
    precision_3m: float  # of those, matched at 3 m (nan when none)


def headings(lane_xy: np.ndarray) -> np.ndarray:
    """[P, 2] unit tangents of a polyline [P, 2] (central differences, one-sided at the ends)."""
    d = np.gradient(lane_xy, axis=0)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)


def gt_lane_kinds(lanes_xy: np.ndarray) -> list[str]:
    """The kind of each GT lane [N, P, 2] of one frame (see the module)."""
    tangents = [headings(lane) for lane in lanes_xy]
    kinds = []
    for i, lane in enumerate(lanes_xy):
        t = tangents[i]
        turn_cos = float(np.clip(t[0] @ t[-1], -1.0, 1.0))
        if np.degrees(np.arccos(turn_cos)) > TURN_DEG:
            kinds.append("turn")
            continue
        mid = np.arange(len(lane))[len(lane) // 4 : len(lane) - len(lane) // 4 or None]
        opposite = np.zeros(len(mid), dtype=bool)
        for j, other in enumerate(lanes_xy):
            if j == i:
                continue
            d = np.linalg.norm(lane[mid, None] - other[None], axis=-1)  # [mid, P]
            nearest = d.argmin(axis=1)
            near_m = d[np.arange(len(mid)), nearest]
            cos = (t[mid] * tangents[j][nearest]).sum(-1)
            opposite |= (near_m >= OPPOSITE_M[0]) & (near_m <= OPPOSITE_M[1]) & (cos < -OPPOSITE_COS)
        kinds.append("two_way" if opposite.mean() > 0.5 else "one_way")
    return kinds


def nearest_lane(pred_xy: np.ndarray, gt_xy: np.ndarray) -> tuple[int, float, float]:
    """The GT lane [N, P, 2] nearest the predicted lane [P, 2] by mean point distance, either way: its index and the
    mean distances to it walked forwards and backwards."""
    forward = np.linalg.norm(pred_xy[None] - gt_xy, axis=-1).mean(-1)
    backward = np.linalg.norm(pred_xy[None, ::-1] - gt_xy, axis=-1).mean(-1)
    j = int(np.minimum(forward, backward).argmin())
    return j, float(forward[j]), float(backward[j])


@dataclass(frozen=True)
class OnewayFigures:
    by_kind: dict[str, KindFigures]  # KINDS
    one_way_misses_reversed: int  # N/2-best misses near a one-way lane, along it backwards
    one_way_misses_beside: int  # … 1.5 m or more aside (an opposite lane invented)
    det_with_one_way: tuple[float, int]  # (DET_l, frames) of the frames with a one-way GT lane
    det_without_one_way: tuple[float, int]


def oneway_figures(gt_path: Path, pred_path: Path) -> OnewayFigures:
    gt = load_lane_sets(gt_path, is_gt=True)
    pred = load_lane_sets(pred_path, is_gt=False)
    keys = list(gt)
    result = evaluate(gt, pred, thresholds_m=(3.0,))
    gt_kinds = {k: gt_lane_kinds(lane_points_xy(gt[k])) if len(gt[k]) else [] for k in keys}
    n_gt = sum(len(v) for v in gt_kinds.values())
    in_top = top_ranked(np.concatenate([pred[k].confidence for k in keys]), n_gt // 2)
    top_kind: list[str] = []
    top_hit: list[bool] = []
    reversed_ = beside = offset = 0
    for fi, key in enumerate(keys):
        p_xy, g_xy = lane_points_xy(pred[key]), lane_points_xy(gt[key])
        for pi, match in enumerate(result.matches["3.0"][fi]):
            if not in_top[offset + pi]:
                continue
            if match is not None:
                top_kind.append(gt_kinds[key][int(match)])
                top_hit.append(True)
                continue
            j, forward_m, backward_m = nearest_lane(p_xy[pi], g_xy) if len(g_xy) else (-1, np.inf, np.inf)
            dist_m = min(forward_m, backward_m)
            top_kind.append(gt_kinds[key][j] if dist_m < NEAR_M else "off")
            top_hit.append(False)
            if top_kind[-1] == "one_way":
                reversed_ += backward_m < REVERSED_M and backward_m + REVERSED_MARGIN_M < forward_m
                beside += dist_m >= REVERSED_M
        offset += len(p_xy)
    all_gt = [kind for v in gt_kinds.values() for kind in v]
    kinds_arr, hits = np.array(top_kind), np.array(top_hit, dtype=bool)
    by_kind = {}
    for kind in KINDS:
        sel = kinds_arr == kind
        by_kind[kind] = KindFigures(
            all_gt.count(kind) / max(len(all_gt), 1) if kind != "off" else float("nan"),
            float(sel.mean()) if len(sel) else float("nan"),
            float(hits[sel].mean()) if sel.any() else float("nan"),
        )
    with_one_way = [k for k in keys if "one_way" in gt_kinds[k]]
    without = [k for k in keys if "one_way" not in gt_kinds[k]]
    return OnewayFigures(
        by_kind, reversed_, beside, det_of_frames(gt, pred, with_one_way), det_of_frames(gt, pred, without)
    )


@dataclass(frozen=True)
class WorldFacts:
    major_street_share: float  # of the network's street length
    one_way_lane_metre_share: float  # of its lane-metres
    train_one_way_lanes: float  # share of the training split's lanes that are one-way (gt_lane_kinds)
    train_frames_with_one_way: float


def world_facts(folder: Path) -> WorldFacts:
    """The road network and training-split figures of a runner world OUT/<world>/ (world/world.json, ds/)."""
    from smartdata.geometry.polyline import length_m, resample_by_arc_length
    from smartdata.shards.reader import DatasetReader
    from smartdata.sim.road_network import generate_network

    params = json.loads((folder / "world" / "world.json").read_text())["parameters"]
    net = generate_network(int(params["seed"]), float(params["size_m"]))
    length = np.array([length_m(s.polyline) for s in net.streets])
    lanes = np.array([s.lanes_fwd + s.lanes_bwd for s in net.streets])
    major = np.array([s.major for s in net.streets])
    one_way = np.array([s.oneway for s in net.streets])
    train = set(json.loads((folder / "ds" / "splits.json").read_text())["train"])
    n_lanes = n_one_way = frames = frames_with = 0
    columns = ["frame_id", "lane_points"]
    for row in DatasetReader(folder / "ds").iter_rows(columns=columns, frame_ids=train):
        frame_lanes = [np.asarray(p, np.float64)[:, :2] for p in row["lane_points"]]  # every type, as gt_val.json
        kinds = gt_lane_kinds(np.asarray([resample_by_arc_length(p, 11) for p in frame_lanes])) if frame_lanes else []
        n_lanes += len(kinds)
        n_one_way += kinds.count("one_way")
        frames += 1
        frames_with += "one_way" in kinds
    return WorldFacts(
        float(length[major].sum() / length.sum()),
        float((length * lanes)[one_way].sum() / (length * lanes).sum()),
        n_one_way / max(n_lanes, 1),
        frames_with / max(frames, 1),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the runner's worlds folder (e.g. out/heldout)")
    ap.add_argument("run", help="ROW_sSEED, as in pred_<ROW_sSEED>.json")
    ap.add_argument("worlds", nargs="+")
    ap.add_argument("--worlds-facts", action="store_true", help="the worlds' road networks and training splits instead")
    args = ap.parse_args()
    if args.worlds_facts:
        print(
            "| world | major streets (of street length) | one-way lane-metres "
            "| training lanes one-way | training frames with one |"
        )
        print("| --- " * 5 + "|")
        for world in args.worlds:
            f = world_facts(args.out / world)
            cells = (
                f.major_street_share,
                f.one_way_lane_metre_share,
                f.train_one_way_lanes,
                f.train_frames_with_one_way,
            )
            print(f"| {world} | " + " | ".join(f"{v:.3f}" for v in cells) + " |", flush=True)
        return
    head = ["world"] + [f"{k}: GT share / top-N/2 share / precision@3 m" for k in KINDS]
    head += ["one-way misses: reversed / beside", "DET_l of frames with a one-way lane (frames)", "without (frames)"]
    print("| " + " | ".join(head) + " |")
    print("| --- " * len(head) + "|")
    for world in args.worlds:
        folder = args.out / world
        figures = oneway_figures(folder / "gt_val.json", folder / f"pred_{args.run}.json")
        cells = [world] + [
            f"{f.gt_share:.2f} / {f.top_share:.2f} / {f.precision_3m:.3f}".replace("nan", "—")
            for f in figures.by_kind.values()
        ]
        cells.append(f"{figures.one_way_misses_reversed} / {figures.one_way_misses_beside}")
        cells += [f"{det:.3f} ({n})" for det, n in (figures.det_with_one_way, figures.det_without_one_way)]
        print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
