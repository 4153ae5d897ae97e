"""Junction connectors added to a written prediction file, without the model: the same ``complete_junctions`` that
``smart predict --junction-connectors`` runs, on the lanes, scores and (already calibrated) topology of
``pred_<row>.json``. Up to the file's rounding (points 1 mm, topology 1e-4) the result is what predict-time
connectors give; here the settings can be varied in seconds.

    python experiments/connectors_offline.py PRED.json OUT.json [--max-lanes 30] [--min-score 0.03] ...
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

import numpy as np

from smartmodel.evaluation.io import load_lane_sets
from smartmodel.evaluation.write import write_predictions
from smartmodel.model.junction_connectors import ConnectorSettings, complete_junctions
from smartmodel.model.postprocess import prediction_frame


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pred", type=Path)
    ap.add_argument("out", type=Path)
    for f in fields(ConnectorSettings):
        ap.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), default=f.default)
    args = ap.parse_args()
    settings = ConnectorSettings(**{f.name: getattr(args, f.name) for f in fields(ConnectorSettings)})
    preds = load_lane_sets(args.pred, is_gt=False)
    out = {}
    for fid, lanes in preds.items():
        points = np.asarray(lanes.points, dtype=np.float32).reshape(-1, 11, 3)
        scores = np.asarray(lanes.confidence, dtype=np.float64)
        topology = np.asarray(lanes.topology_lclc, dtype=np.float64).reshape(len(scores), len(scores))
        p, s, t = complete_junctions(points, scores, topology, settings)
        out[fid] = prediction_frame(p, s, t, np.argsort(-s, kind="stable"))
    n = write_predictions(args.out, out)
    print(f"{n} frames → {args.out} ({settings})")


if __name__ == "__main__":
    main()
