"""Where a model's best-scored lanes go wrong by the kind of road under them: one-way roads, two-way roads, turns.

Every GT lane of a validation split is given a kind from the frame's own lanes: ``turn`` if its heading changes by more
than TURN_DEG along it; ``two_way`` if its middle points have a lane running the opposite way beside them
(OPPOSITE_M lateral, heading cosine below -OPPOSITE_COS; the widest simulated road, 4 + 4 lanes and a median, is
about 32 m wide, and parallel streets lie 90 m or more apart); else ``one_way`` (a road whose opposite lane lies
outside the crop counts here too). Of the N/2 best-scored predictions of the world (all frames pooled, as DET_l's AP
ranks them; N the GT lanes), each hit at 3 m takes the kind of the GT lane it matched and each miss the kind of the GT
lane nearest to it (mean point distance, either direction) if within NEAR_M, else ``off``. Per kind: the share of the GT
lanes, the share of the N/2 best predictions, and their precision at 3 m; then DET_l of the frames with a one-way lane
and of those without, each set evaluated alone.

    python -m experiments.diagnostics.oneway_precision out/heldout sat_s0 tune11 test101 ...

reads OUT/<world>/gt_val.json and OUT/<world>/pred_<ROW_SEED>.json (issue 29: why satellite only trails on test101).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.io import load_lane_sets

from .precision_at_gt_count import lane_points_xy

KINDS = ("one_way", "two_way", "turn", "off")
TURN_DEG = 30.0
OPPOSITE_M = (1.5, 35.0)
OPPOSITE_COS = 0.8
NEAR_M = 5.0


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


def nearest_lane(pred_xy: np.ndarray, gt_xy: np.ndarray) -> tuple[int, float]:
    """Index of the GT lane [N, P, 2] nearest the predicted lane [P, 2] (mean point distance, either way), and it."""
    forward = np.linalg.norm(pred_xy[None] - gt_xy, axis=-1).mean(-1)
    backward = np.linalg.norm(pred_xy[None, ::-1] - gt_xy, axis=-1).mean(-1)
    both = np.minimum(forward, backward)
    j = int(both.argmin())
    return j, float(both[j])


@dataclass(frozen=True)
class OnewayFigures:
    by_kind: dict[str, KindFigures]  # KINDS
    det_with_one_way: tuple[float, int]  # (DET_l, frames) of the frames with a one-way GT lane
    det_without_one_way: tuple[float, int]


def det_of(gt: dict, pred: dict, keys: list[str]) -> tuple[float, int]:
    return (evaluate({k: gt[k] for k in keys}, {k: pred[k] for k in keys}).DET_l if keys else float("nan")), len(keys)


def oneway_figures(gt_path: Path, pred_path: Path) -> OnewayFigures:
    gt = load_lane_sets(gt_path, is_gt=True)
    pred = load_lane_sets(pred_path, is_gt=False)
    keys = list(gt)
    result = evaluate(gt, pred, thresholds_m=(3.0,))
    gt_kinds = {k: gt_lane_kinds(lane_points_xy(gt[k])) if len(gt[k]) else [] for k in keys}
    n_gt = sum(len(v) for v in gt_kinds.values())
    conf = np.concatenate([pred[k].confidence for k in keys])
    threshold = np.sort(conf)[::-1][max(n_gt // 2 - 1, 0)] if len(conf) else np.inf
    top_kind: list[str] = []
    top_hit: list[bool] = []
    for fi, key in enumerate(keys):
        p_xy, g_xy = lane_points_xy(pred[key]), lane_points_xy(gt[key])
        for pi, match in enumerate(result.matches["3.0"][fi]):
            if pred[key].confidence[pi] < threshold:
                continue
            if match is not None:
                top_kind.append(gt_kinds[key][int(match)])
                top_hit.append(True)
                continue
            j, dist_m = nearest_lane(p_xy[pi], g_xy) if len(g_xy) else (-1, np.inf)
            top_kind.append(gt_kinds[key][j] if dist_m < NEAR_M else "off")
            top_hit.append(False)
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
    return OnewayFigures(by_kind, det_of(gt, pred, with_one_way), det_of(gt, pred, without))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the runner's worlds folder (e.g. out/heldout)")
    ap.add_argument("run", help="ROW_sSEED, as in pred_<ROW_sSEED>.json")
    ap.add_argument("worlds", nargs="+")
    args = ap.parse_args()
    head = ["world"] + [f"{k}: GT share / top-N/2 share / precision@3 m" for k in KINDS]
    head += ["DET_l of frames with a one-way lane (frames)", "without (frames)"]
    print("| " + " | ".join(head) + " |")
    print("| --- " * len(head) + "|")
    for world in args.worlds:
        folder = args.out / world
        figures = oneway_figures(folder / "gt_val.json", folder / f"pred_{args.run}.json")
        cells = [world] + [
            f"{f.gt_share:.2f} / {f.top_share:.2f} / {f.precision_3m:.3f}".replace("nan", "—")
            for f in figures.by_kind.values()
        ]
        cells += [f"{det:.3f} ({n})" for det, n in (figures.det_with_one_way, figures.det_without_one_way)]
        print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
