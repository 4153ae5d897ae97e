"""Lookups in a route-prior file (``route_lookup.RoutePriors.at``): the lane graph alone, and lanes with the BEV
features warped into the query's ego frame (bilinear, nearest), against the baseline of reading the whole file
(what a file without per-pose records would cost), measured in the same run. No torch.

    python benchmarks/bench_route_lookup.py [--file ROUTE.srp] [--km 5] [--shape 64,50,25] [--lookups 300]

Without ``--file`` a synthetic route is written first: a straight route of ``--km`` kilometres, a pose every 10 m,
smooth features of ``--shape`` (D, H, W; ``256,200,100`` is smart_paper's grid) coded int8 + zlib, 48 lanes a pose.
Queries fall uniformly along the route, up to 4 m beside it and 20° off its heading. Prints the file size per km.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from smartdata.route.local_frame import LocalFrame
from smartmodel.inference.route_file import RouteFileWriter
from smartmodel.inference.route_lookup import RoutePriors

LAT0, LON0 = 30.29, -97.70


def synthetic_route(path: Path, km: float, shape: tuple[int, int, int], spacing_m: float = 10.0) -> float:
    """Write the route; returns its length in metres."""
    d, h, w = shape
    rng = np.random.default_rng(0)
    base = rng.normal(size=(d, h // 5 + 2, w // 5 + 2)).astype(np.float32)
    smooth = np.kron(base, np.ones((5, 5), np.float32))[:, :h, :w]  # low-frequency, like fused BEV features
    frame = LocalFrame(LAT0, LON0)
    n = int(km * 1000 / spacing_m) + 1
    writer = RouteFileWriter(path, "int8", "zlib")
    lanes = rng.uniform(-50, 50, size=(48, 11, 3)).astype(np.float32)
    for k in range(n):
        x = k * spacing_m
        lat, lon = frame.to_wgs84(x, 0.0)
        pose = dict(pose_index=k, s_m=x, lat_deg=float(lat), lon_deg=float(lon), x_m=x, y_m=0.0,
                    heading_local_rad=0.0, lateral_offset_m=0.0,
                    heading_enu_rad=frame.heading_enu_rad(0.0, float(lat), float(lon)))  # fmt: skip
        feats = smooth + 0.1 * rng.normal(size=smooth.shape).astype(np.float32)
        writer.add(pose, lanes, rng.uniform(size=48).astype(np.float32), rng.uniform(size=(48, 48)), feats)
    footer = {
        "route": {"name": "synthetic", "route_id": "bench000", "length_m": (n - 1) * spacing_m, "spacing_m": spacing_m},
        "local_frame": {"lat0_deg": LAT0, "lon0_deg": LON0},
        "grid": {"bev_h": h, "bev_w": w, "x_max_m": 50.0, "y_max_m": 25.0},
    }
    writer.close(footer)
    return (n - 1) * spacing_m


def queries(rp: RoutePriors, n: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(1)
    p = rp.file.poses
    out = []
    for _ in range(n):
        k = int(rng.integers(0, len(p) - 1))
        t = float(rng.uniform())
        x = (1 - t) * p["x_m"][k] + t * p["x_m"][k + 1]
        y = (1 - t) * p["y_m"][k] + t * p["y_m"][k + 1] + float(rng.uniform(-4, 4))
        lat, lon = rp.frame.to_wgs84(x, y)
        heading = rp.frame.heading_enu_rad(float(p["heading_local_rad"][k]) + math.radians(rng.uniform(-20, 20)),
                                           float(lat), float(lon))  # fmt: skip
        out.append((float(lat), float(lon), heading))
    return out


def per_call_ms(fn, items, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for it in items:
            fn(it)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--file", type=Path, default=None)
    ap.add_argument("--km", type=float, default=5.0)
    ap.add_argument("--shape", default="64,50,25", help="D,H,W of the synthetic features (smart_tiny's grid)")
    ap.add_argument("--lookups", type=int, default=300)
    args = ap.parse_args()
    tmp = None
    path = args.file
    if path is None:
        tmp = tempfile.TemporaryDirectory()
        path = Path(tmp.name) / "route.srp"
        shape = tuple(int(v) for v in args.shape.split(","))
        t0 = time.perf_counter()
        synthetic_route(path, args.km, shape)
        print(f"wrote a synthetic {args.km:g} km route, features {shape}, in {time.perf_counter() - t0:.1f} s")
    with RoutePriors.open(path) as rp:
        km = rp.file.footer["route"]["length_m"] / 1000
        size = os.path.getsize(path)
        per_km = size / 1e6 / max(km, 1e-9)
        print(f"{path.name}: {len(rp)} poses, {size / 1e6:.1f} MB, {per_km:.2f} MB/km "
              f"(50 km ≈ {per_km * 50 / 1000:.2f} GB), stored features {rp.file.feature_shape}")  # fmt: skip
        qs = queries(rp, args.lookups)
        lanes = per_call_ms(lambda q: rp.at(*q, features=False, max_distance_m=1e9), qs)
        bilinear = per_call_ms(lambda q: rp.at(*q, max_distance_m=1e9), qs)
        nearest = per_call_ms(lambda q: rp.at(*q, max_distance_m=1e9, interpolation="nearest"), qs)

        def whole_file(_q) -> None:
            with open(path, "rb") as fh:
                fh.read()

        baseline = per_call_ms(whole_file, qs[: max(3, min(len(qs), 30))], repeats=1)
    print(f"{'lookup':<34}{'ms':>9}{'× faster than reading the file':>34}")
    for name, ms in [("lanes only (features=False)", lanes), ("lanes + features, bilinear", bilinear),
                     ("lanes + features, nearest", nearest), ("baseline: read the whole file", baseline)]:  # fmt: skip
        print(f"{name:<34}{ms:>9.3f}{baseline / ms:>34.1f}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
