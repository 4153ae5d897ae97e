"""Benchmark: warm-cache satellite crops per second on one core (500 × 250 at 0.2 m/px, zoom 20), and
tile requests per frame for a 0.5 Hz sampled AV2 scenario, with and without deduplication.

Tiles: textured JPEGs (256 px, quality 90) served over loopback and fetched once into a fresh cache
(the warm cache); crops then read tiles from the disk cache through the decoded-tile LRU.
Baseline, in the same run: the same crops with the LRU disabled (every tile read and decoded per frame).

    .venv/bin/python benchmarks/bench_sat_crop.py
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2
import numpy as np

cv2.setNumThreads(1)

from smartdata.av2.frames import SamplingConfig, sample_frames  # noqa: E402
from smartdata.av2.inputs import discover_inputs  # noqa: E402
from smartdata.raster.satellite_crop import SatelliteCropper  # noqa: E402
from smartdata.tiles.loopback_server import TileServer  # noqa: E402
from smartdata.tiles.provider import TileProvider, open_tile_provider  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "data/samples/av2/motion_forecasting/0a1e6f0a-1817-4a98-b02e-db8c9327d151"


def textured_jpeg(t) -> bytes:
    rng = np.random.default_rng(t.x * 1_000_003 + t.y)
    base = cv2.resize(rng.integers(60, 200, (32, 32, 3), dtype=np.uint8), (256, 256), interpolation=cv2.INTER_CUBIC)
    noise = rng.normal(0, 12, (256, 256, 3))
    return cv2.imencode(".jpg", np.clip(base + noise, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 90])[
        1
    ].tobytes()


def main() -> None:
    item = discover_inputs(SCENARIO)[0]
    frames_10hz = sample_frames(item, SamplingConfig(10.0))
    frames_05hz = sample_frames(item, SamplingConfig(0.5))
    with (
        tempfile.TemporaryDirectory() as tmp,
        TileServer(TileProvider("tex", "tex", 256, "jpg", textured_jpeg), "jpg") as srv,
    ):
        provider = open_tile_provider(srv.url_template, cache_root=tmp, workers=8, rate_limit_rps=0)
        cropper = SatelliteCropper(provider, zoom=20)
        per_frame = [cropper.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad) for f in frames_05hz]
        naive = sum(len(t) for t in per_frame)
        unique = len({t for ts in per_frame for t in ts})
        all_tiles = {t for f in frames_10hz for t in cropper.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad)}
        t0 = time.perf_counter()
        provider.prefetch(all_tiles)
        t_fetch = time.perf_counter() - t0

        poses = [(f.lat_deg, f.lon_deg, f.heading_enu_rad) for f in frames_10hz] * 3
        cropper.crop(*poses[0])  # warm imports
        t0 = time.perf_counter()
        for p in poses:
            cropper.crop(*p)
        t_lru = time.perf_counter() - t0

        nolru = SatelliteCropper(provider, zoom=20, lru_tiles=0)
        t0 = time.perf_counter()
        for p in poses[:60]:
            nolru.crop(*p)
        t_nolru = (time.perf_counter() - t0) / 60 * len(poses)

    rate, base = len(poses) / t_lru, len(poses) / t_nolru
    print(
        f"tiles per 0.5 Hz frame ({len(frames_05hz)} frames of scenario {item.input_id[:8]}): "
        f"{naive / len(frames_05hz):.1f} without dedup, {unique / len(frames_05hz):.1f} after dedup "
        f"({naive / unique:.2f}x fewer requests)"
    )
    print(f"prefetch of {len(all_tiles)} tiles over loopback: {t_fetch:.2f} s")
    print(
        f"warm-cache crops (500x250, z20, one core): {rate:,.0f} crops/s (goal >= 200); decoded-tile LRU hit rate "
        f"{cropper.lru.hits / max(1, cropper.lru.hits + cropper.lru.misses):.2f}"
    )
    print(f"baseline without the LRU: {base:,.0f} crops/s -> LRU speed-up {rate / base:.1f}x")


if __name__ == "__main__":
    main()
