"""The ``make demo`` report: metrics table (model vs the SD-only baseline), loss curve, prediction PNGs."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from smartdata.atomic import atomic_write_text


def loss_curve_png(metrics_jsonl: Path, out: Path, size: tuple[int, int] = (640, 320)) -> None:
    rows = [json.loads(l) for l in metrics_jsonl.read_text().splitlines() if '"loss"' in l]
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    if len(rows) >= 2:
        steps = np.array([r["step"] for r in rows], float)
        loss = np.log10(np.maximum([r["loss"] for r in rows], 1e-6))
        x = 40 + (steps - steps.min()) / max(np.ptp(steps), 1) * (w - 60)
        y = h - 30 - (loss - loss.min()) / max(np.ptp(loss), 1e-9) * (h - 60)
        cv2.polylines(img, [np.stack([x, y], 1).astype(np.int32)], False, (200, 60, 30), 2, cv2.LINE_AA)
        cv2.putText(
            img,
            f"log10 loss: {loss.max():.2f} -> {loss.min():.2f}",
            (45, 20),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        cv2.putText(
            img,
            f"steps {int(steps.min())}..{int(steps.max())}",
            (45, h - 8),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
    cv2.line(img, (40, h - 30), (w - 20, h - 30), (0, 0, 0), 1)
    cv2.line(img, (40, 20), (40, h - 30), (0, 0, 0), 1)
    cv2.imwrite(str(out), img)


def write_report(out_dir: Path, results: dict[str, dict], pngs: list[str], top_lanes: int = 15) -> Path:
    lines = [
        "# smart demo report",
        "",
        "SMART tiny with the shipped recipe, trained a few minutes on 2 CPU cores on the training split of a small",
        "**simulated** world (procedural roads, OSM and imagery), then evaluated on that world's geo-disjoint",
        "validation split and, unchanged, on the embedded sample (real AV2 scenarios and real OSM, imagery",
        "rendered by the project). Post-processing: the run's [predict] settings.",
        "",
        "| method — frames | DET_l | TOP_ll | DET_l @1/2/3 m | frames |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, r in results.items():
        per = " / ".join(f"{v:.3f}" for v in r["DET_l_per_threshold"].values())
        lines.append(f"| {name} | {r['DET_l']:.4f} | {r['TOP_ll']:.4f} | {per} | {r.get('n_frames', '')} |")
    lines += [
        "",
        "![loss curve](loss_curve.png)",
        "",
        f"Demo-world validation frames: ground truth in cyan, the {top_lanes} best-scored predicted lanes in magenta.",
        "",
    ] + [f"![{p}]({p})" for p in pngs]
    path = out_dir / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path
