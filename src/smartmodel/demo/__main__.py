"""``python -m smartmodel.demo OUT WORLD_DS``: assemble the demo report from the files ``make demo`` wrote: the
model and the SD-only heuristic on the simulated demo world's validation frames and on the real sample's."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from smartdata.dataset.preview import write_preview
from smartdata.shards.reader import DatasetReader

from .report import loss_curve_png, write_report

TOP_LANES = 15  # lanes drawn per picture: the best-scored (a few minutes of training leave every score low)


def main(out: str, world_ds: str, pictures: int = 3) -> None:
    d = Path(out)
    results = {}
    for key, where in (("world", "demo world (simulated), val"), ("sample", "real sample (rendered imagery), val")):
        results[f"SMART tiny, SD + satellite — {where}"] = json.loads((d / f"eval_smart_{key}.json").read_text())
        results[f"SD-only heuristic — {where}"] = json.loads((d / f"eval_sd_{key}.json").read_text())
    loss_curve_png(d / "run" / "metrics.jsonl", d / "loss_curve.png")
    pred = json.loads((d / "pred_smart_world.json").read_text())
    reader = DatasetReader(world_ds)
    pngs = []
    for fid in sorted(pred)[:: max(1, len(pred) // pictures)][:pictures]:
        ranked = sorted(pred[fid]["lane_centerline"], key=lambda ln: -ln["confidence"])
        lanes = [ln["points"] for ln in ranked[:TOP_LANES]]
        name = f"pred_{fid}.png"
        write_preview(reader.row(fid), d / name, extra_lanes=lanes)
        pngs.append(name)
    print(write_report(d, results, pngs, TOP_LANES))


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit("usage: python -m smartmodel.demo OUT WORLD_DS [PICTURES]")
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:]))
