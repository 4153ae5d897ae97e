"""``python -m smartmodel.demo OUT``: assemble the demo report from the files ``make demo`` wrote."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from smartdata.dataset.preview import write_preview
from smartdata.shards.reader import DatasetReader

from .demo_report import loss_curve_png, write_report


def main(out: str, data: str = "out/sample") -> None:
    d = Path(out)
    results = {
        "SMART (smart_tiny, SD + satellite)": json.loads((d / "eval_smart.json").read_text()),
        "SD-only heuristic baseline": json.loads((d / "eval_sd.json").read_text()),
    }
    loss_curve_png(d / "run" / "metrics.jsonl", d / "loss_curve.png")
    pred = json.loads((d / "pred_smart.json").read_text())
    reader = DatasetReader(data)
    pngs = []
    for fid in sorted(pred)[:: max(1, len(pred) // 3)][:3]:
        lanes = [l["points"] for l in pred[fid]["lane_centerline"] if l["confidence"] >= 0.1]
        name = f"pred_{fid}.png"
        write_preview(reader.row(fid), d / name, extra_lanes=lanes)
        pngs.append(name)
    print(write_report(d, results, pngs))


if __name__ == "__main__":
    main(*sys.argv[1:])
