"""Junction connectors added to a written prediction file, without the model: the same ``complete_junctions`` that
``smart predict --junction-connectors`` runs, on the lanes, scores and (already calibrated) topology of
``pred_<row>.json``. Up to the file's rounding (points 1 mm, topology 1e-4) the result is what predict-time
connectors give; here the settings can be varied in seconds. ``--border-snap-m M`` then carries lane ends within M
metres of the crop's border onto it, as ``smart predict --border-snap-m`` does after the connectors
(``model.border_snap``); ``--no-connectors`` applies only that.

    python -m experiments.diagnostics.connectors_offline PRED.json OUT.json [--max-lanes 30] [--min-score 0.03] ...
    python -m experiments.diagnostics.connectors_offline PRED.json OUT.json --no-connectors --border-snap-m 1.5
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

import numpy as np

from smartmodel.evaluation.io import load_lane_sets
from smartmodel.evaluation.write import write_predictions
from smartmodel.model.postprocess.border_snap import snap_ends_to_border
from smartmodel.model.postprocess.junction_connectors import ConnectorSettings, complete_junctions
from smartmodel.model.postprocess.predictions import prediction_frame


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pred", type=Path)
    ap.add_argument("out", type=Path)
    for f in fields(ConnectorSettings):
        ap.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), default=f.default)
    ap.add_argument("--connectors", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--border-snap-m", type=float, default=0.0)
    args = ap.parse_args()
    settings = ConnectorSettings(**{f.name: getattr(args, f.name) for f in fields(ConnectorSettings)})
    preds = load_lane_sets(args.pred, is_gt=False)
    out = {}
    for fid, lanes in preds.items():
        points = np.asarray(lanes.points, dtype=np.float32).reshape(-1, 11, 3)
        scores = np.asarray(lanes.confidence, dtype=np.float64)
        topology = np.asarray(lanes.topology_lclc, dtype=np.float64).reshape(len(scores), len(scores))
        p, s, t = points, scores, topology
        if args.connectors:
            p, s, t = complete_junctions(p, s, t, settings)
        if args.border_snap_m > 0:
            p = snap_ends_to_border(p, args.border_snap_m)
        out[fid] = prediction_frame(p, s, t, np.argsort(-s, kind="stable"))
    n = write_predictions(args.out, out)
    done = [str(settings)] if args.connectors else []
    done += [f"border snap {args.border_snap_m:g} m"] if args.border_snap_m > 0 else []
    print(f"{n} frames → {args.out} ({', '.join(done) or 'unchanged'})")


if __name__ == "__main__":
    main()
