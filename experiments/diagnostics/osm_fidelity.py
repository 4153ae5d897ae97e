"""How far the SD map (OSM) of a dataset sits from its HD-map lanes: the figures that say whether a simulated
world's OSM is as poor as the real one (issue 13: a simulated OSM that is too clean hands the SD-only model its
lanes and topology for free).

    python -m experiments.diagnostics.osm_fidelity DATASET [DATASET ...] [--split val] [--frames 400]

Per dataset, over its frames (ego frame, metres, the 100 m x 50 m region):
  lane_to_sd_p50/p90_m   distance from every GT lane point to the nearest SD polyline
  lanes_uncovered        share of GT lanes whose mean distance to the SD map is over 8 m (no road drawn near them)
  sd_to_lane_p50_m       distance from every SD vertex to the nearest GT lane point
  sd_spurious            share of SD polylines whose mean distance to the GT lanes is over 8 m
  junction_to_sd_p50_m   distance from the middle of every GT intersection lane to the nearest SD junction vertex
                         (a vertex shared by two polylines, or a polyline end inside the region); frames with no
                         SD junction vertex are left out
  lanes_tag_known        share of SD polylines with a lanes count
  sd_per_frame, lanes_per_frame
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from smartdata.shards.reader import DatasetReader

UNCOVERED_M = 8.0
COLUMNS = ["frame_id", "sd_points", "sd_lanes", "lane_points", "lane_is_intersection"]


def _point_to_segments_m(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """[N] distance of each point [N, 2] to the nearest of the segments [S, 2, 2]."""
    if len(segments) == 0:
        return np.full(len(points), np.inf)
    a, b = segments[:, 0], segments[:, 1]  # [S, 2]
    ab = b - a
    t = ((points[:, None, :] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12)[None]
    closest = a[None] + np.clip(t, 0, 1)[..., None] * ab[None]  # [N, S, 2]
    return np.sqrt(((points[:, None, :] - closest) ** 2).sum(-1)).min(1)


def _segments(polylines: list[np.ndarray]) -> np.ndarray:
    segs = [np.stack([p[:-1], p[1:]], 1) for p in polylines if len(p) >= 2]
    return np.concatenate(segs) if segs else np.zeros((0, 2, 2))


def _junction_vertices(polylines: list[np.ndarray], half_length_m: float = 49.0, half_width_m: float = 24.0):
    """Vertices shared by two SD polylines (within 0.5 m), and polyline ends well inside the region (a way that
    ends at a junction node), as [J, 2]."""
    verts = [(i, p) for i, line in enumerate(polylines) for p in line]
    if not verts:
        return np.zeros((0, 2))
    owner = np.array([i for i, _ in verts])
    xy = np.array([p for _, p in verts])
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    shared = ((d < 0.5) & (owner[:, None] != owner[None])).any(1)
    ends = []
    for line in polylines:
        for p in (line[0], line[-1]):
            if abs(p[0]) < half_length_m - 2 and abs(p[1]) < half_width_m - 2:
                ends.append(p)
    out = [xy[shared]] + ([np.array(ends)] if ends else [])
    return np.concatenate(out)


def fidelity(folder: Path, split: str | None, frames: int) -> dict:
    reader = DatasetReader(folder)
    ids = None
    splits = folder / "splits.json"
    if split and splits.is_file():
        ids = set(json.loads(splits.read_text())[split])
    lane_d, sd_d, junction_d = [], [], []
    uncovered = spurious = n_lanes = n_sd = known = n_frames = 0
    for row in reader.iter_rows(columns=COLUMNS, frame_ids=ids):
        sd = [np.asarray(p, dtype=np.float64) for p in row["sd_points"] if len(p) >= 2]
        lanes = [np.asarray(p, dtype=np.float64)[:, :2] for p in row["lane_points"] if len(p) >= 2]
        if not lanes:
            continue
        n_frames += 1
        segs, lane_segs = _segments(sd), _segments(lanes)
        for lane in lanes:
            d = _point_to_segments_m(lane, segs)
            lane_d.append(d)
            uncovered += bool(d.mean() > UNCOVERED_M)
        n_lanes += len(lanes)
        for line in sd:
            d = _point_to_segments_m(line, lane_segs)
            sd_d.append(d)
            spurious += bool(d.mean() > UNCOVERED_M)
        n_sd += len(sd)
        known += sum(int(k) >= 0 for k in row["sd_lanes"])
        junctions = _junction_vertices(sd)
        for lane, inter in zip(lanes, row["lane_is_intersection"]):
            if inter:
                mid = lane[len(lane) // 2][None]
                junction_d.append(np.sqrt(((junctions - mid) ** 2).sum(-1)).min() if len(junctions) else np.inf)
        if n_frames >= frames:
            break
    lane_all = np.concatenate(lane_d)
    sd_all = np.concatenate(sd_d) if sd_d else np.array([np.inf])
    jd = np.array(junction_d)
    jd = jd[np.isfinite(jd)]  # frames whose SD map has no junction vertex at all count in none of the two
    return {
        "dataset": str(folder),
        "frames": n_frames,
        "lane_to_sd_p50_m": round(float(np.median(lane_all)), 2),
        "lane_to_sd_p90_m": round(float(np.quantile(lane_all, 0.9)), 2),
        "lanes_uncovered": round(uncovered / max(n_lanes, 1), 3),
        "sd_to_lane_p50_m": round(float(np.median(sd_all)), 2),
        "sd_spurious": round(spurious / max(n_sd, 1), 3),
        "junction_to_sd_p50_m": round(float(np.median(jd)), 2) if len(jd) else None,
        "junction_to_sd_p90_m": round(float(np.quantile(jd, 0.9)), 2) if len(jd) else None,
        "lanes_tag_known": round(known / max(n_sd, 1), 3),
        "sd_per_frame": round(n_sd / max(n_frames, 1), 1),
        "lanes_per_frame": round(n_lanes / max(n_frames, 1), 1),
    }


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", type=Path)
    ap.add_argument("--split", default="val", help="a split of the dataset's splits.json ('' = every frame)")
    ap.add_argument("--frames", type=int, default=400)
    args = ap.parse_args(argv)
    for folder in args.datasets:
        print(json.dumps(fidelity(folder, args.split or None, args.frames)))


if __name__ == "__main__":
    main(sys.argv[1:])
