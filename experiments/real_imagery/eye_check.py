"""A zoomed picture of one frame's crop with its GT lane centrelines (1 px, red) for checking registration by eye.

Pictures of research-only imagery must stay under ``out/`` (git-ignored): the script refuses any other place.

    .venv/bin/python experiments/real_imagery/eye_check.py DATASET FRAME_ID --out out/real_imagery/x.png \
        [--x-m -10 20] [--y-m -12 12] [--scale 3]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]


def find_row(dataset: Path, frame_id: str) -> dict:
    cols = ["frame_id", "sat_jpeg", "lane_points", "lane_is_intersection"]
    for shard in sorted(dataset.rglob("*.parquet")):
        pf = pq.ParquetFile(shard)
        if "sat_res_m_per_px" in pf.schema_arrow.names:
            cols_here = [*cols, "sat_res_m_per_px"]
        else:
            cols_here = cols
        t = pf.read(columns=cols_here)
        ids = t.column("frame_id").to_pylist()
        if frame_id in ids:
            return t.slice(ids.index(frame_id), 1).to_pylist()[0]
    raise SystemExit(f"{frame_id} not in {dataset}")


def ego_to_px(pts: np.ndarray, res: float) -> np.ndarray:
    """Ego (x fwd, y left) metres → (col, row) pixel coordinates of the BEV raster (DESIGN.md)."""
    return np.stack([(25.0 - pts[:, 1]) / res - 0.5, (50.0 - pts[:, 0]) / res - 0.5], axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("frame_id")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--x-m", type=float, nargs=2, default=(-15.0, 25.0))
    ap.add_argument("--y-m", type=float, nargs=2, default=(-15.0, 15.0))
    ap.add_argument("--scale", type=int, default=3)
    args = ap.parse_args()
    out = args.out.resolve()
    if not out.is_relative_to(ROOT / "out"):
        raise SystemExit(f"--out must lie under {ROOT / 'out'} (research-only imagery stays out of the project)")
    row = find_row(args.dataset, args.frame_id)
    res = float(row.get("sat_res_m_per_px") or 0.2)
    img = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    s = args.scale
    big = cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_CUBIC)
    for pts, inter in zip(row["lane_points"], row["lane_is_intersection"]):
        p = np.asarray(pts, dtype=np.float64)[:, :2]
        px = (ego_to_px(p, res) + 0.5) * s - 0.5
        color = (255, 128, 0) if inter else (0, 0, 255)
        cv2.polylines(big, [np.round(px * 4).astype(np.int32)], False, color, 1, cv2.LINE_AA, shift=2)
    x0, x1 = args.x_m
    y0, y1 = args.y_m
    r0, r1 = int((50 - x1) / res * s), int((50 - x0) / res * s)
    c0, c1 = int((25 - y1) / res * s), int((25 - y0) / res * s)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), big[max(r0, 0) : r1, max(c0, 0) : c1])
    print(out)


if __name__ == "__main__":
    main()
