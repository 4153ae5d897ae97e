"""Where a model's TOP_ll goes: recall of turning vs other lanes, and GT links with both ends matched, at 3 m.

For each prediction of a world folder (``pred_<name>.json`` against ``gt_val.json``, experiments.run): the share of
GT lanes matched at the 3 m threshold among lanes that turn by more than 20° (first vs last segment heading:
junction connectors, mostly), shorter than 15 m, and the rest; the GT links (successor pairs) whose two lanes are
both matched, and of those the ones the prediction scores above TOP_ll's fill value.

    python -m experiments.diagnostics.junction_recall out/heldout/tune11 sd_heuristic sd_s0 sat_s0 both_s0
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from smartmodel.evaluation.evaluate import _matched_pred_of_gt, evaluate
from smartmodel.evaluation.io import load_lane_sets
from smartmodel.evaluation.top import FILL_SCORE

THRESHOLD = "3.0"


def lane_kinds(points: np.ndarray) -> np.ndarray:
    """0: turns by more than 20°, 1: shorter than 15 m, 2: other; ``points [N, P, 3]``."""
    xy = points[..., :2]
    first, last = xy[:, 1] - xy[:, 0], xy[:, -1] - xy[:, -2]
    cross = first[:, 0] * last[:, 1] - first[:, 1] * last[:, 0]
    turn_deg = np.degrees(np.abs(np.arctan2(cross, (first * last).sum(1))))
    length_m = np.linalg.norm(np.diff(xy, axis=1), axis=-1).sum(1)
    return np.select([turn_deg > 20, length_m < 15], [0, 1], 2)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", type=Path)
    ap.add_argument("rows", nargs="+")
    args = ap.parse_args()
    gt = load_lane_sets(args.folder / "gt_val.json", True)
    keys = list(gt)
    for name in args.rows:
        pred = load_lane_sets(args.folder / f"pred_{name}.json", False)
        result = evaluate(gt, pred)
        found = np.zeros((3, 2))
        links = both = scored = 0
        for f, key in enumerate(keys):
            g, p = gt[key], pred[key]
            if len(g) == 0:
                continue
            matches = result.matches[THRESHOLD][f] if len(p) else []
            matched = _matched_pred_of_gt(len(g), np.array([-1 if m is None else m for m in matches], dtype=np.int64))
            kinds = lane_kinds(np.asarray(g.points))
            for k in range(3):
                found[k] += ((kinds == k).sum(), ((kinds == k) & (matched >= 0)).sum())
            i, j = np.nonzero(g.topology_lclc)
            ok = (matched[i] >= 0) & (matched[j] >= 0)
            links += len(i)
            both += int(ok.sum())
            scored += int((p.topology_lclc[matched[i[ok]], matched[j[ok]]] > FILL_SCORE).sum()) if ok.any() else 0
        share = found[:, 1] / np.maximum(found[:, 0], 1)
        print(
            f"{name}: recall at {THRESHOLD} m: turning {share[0]:.2f} of {found[0, 0]:.0f}, short {share[1]:.2f} of "
            f"{found[1, 0]:.0f}, other {share[2]:.2f} of {found[2, 0]:.0f}; GT links {links}, "
            f"both ends matched {both}, scored above the fill {scored}"
        )


if __name__ == "__main__":
    main()
