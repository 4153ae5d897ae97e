"""The tile fetcher against the loopback server: faults, cache integrity, token hygiene; sources."""

import hashlib
import logging
import os
import subprocess
import sys
import time

import mercantile
import pytest
import requests

from smartdata.errors import AuthError, CacheMissError
from smartdata.retry_policy import RetryPolicy
from smartdata.tiles.cache import TileCache
from smartdata.tiles.http_fetcher import RateLimiter, TileFetcher
from smartdata.tiles.image_check import decode_tile
from smartdata.tiles.loopback_server import FaultConfig, TileServer
from smartdata.tiles.provider import TileProvider, open_tile_provider
from smartdata.tiles.sources import FolderSource, MBTilesSource, XYZTemplateSource, mapbox_source, write_mbtiles
from smartdata.tiles.tile_math import TileId, quadkey, tiles_for_px_box
from tests.sat_fixtures import coordinate_tile_png

TILES = tiles_for_px_box(0, 0, 256 * 6 - 1, 256 * 4 - 1, 20)  # 24 tiles
TILES = [TileId(20, 245000 + t.x, 420000 + t.y) for t in TILES]


def jpeg_provider():
    import cv2
    import numpy as np

    def read(t):
        rng = np.random.default_rng(t.x * 7 + t.y)
        img = rng.integers(0, 255, (256, 256, 3), dtype=np.uint8)
        return cv2.imencode(".jpg", img)[1].tobytes()

    return TileProvider("synthetic", "test:jpeg", 256, "jpg", read)


def cache_files(root):
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def fetch_all(url_template, cache_root, **kw):
    src = XYZTemplateSource(url_template, subdomains=())
    fetcher = TileFetcher(
        src,
        TileCache(cache_root, src.name, "jpg"),
        workers=4,
        rate_limit_rps=0,
        sleep=lambda s: time.sleep(min(s, 0.01)),
        **kw,
    )
    return fetcher.prefetch(TILES), src


def test_faults_end_with_the_same_tiles_and_a_clean_cache(tmp_path):
    with TileServer(jpeg_provider(), "jpg") as clean:
        ref_report, _ = fetch_all(clean.url_template, tmp_path / "ref")
    assert ref_report.ok and ref_report.downloaded == len(TILES)
    faults = FaultConfig(
        fail_rate=0.15,
        rate_429=0.15,
        truncate_rate=0.1,
        html_rate=0.1,
        slow_rate=0.05,
        slow_ms=800,
        retry_after_s=0.01,
        seed=1,
    )
    with TileServer(jpeg_provider(), "jpg", faults=faults) as bad:
        report, src = fetch_all(
            bad.url_template,
            tmp_path / "faulty",
            timeout_s=0.3,
            policy=RetryPolicy(max_attempts=30, base_delay_s=0.001),
        )
        outcomes = bad.log.outcomes
    assert report.ok and report.downloaded == len(TILES), report.failed
    assert report.retries > 0 and all(outcomes[k] > 0 for k in ("500", "429", "truncate", "html"))
    ref = cache_files(tmp_path / "ref" / "tiles")
    got = cache_files(tmp_path / "faulty" / "tiles")
    assert sorted(ref.values()) == sorted(got.values())  # the same tile bytes
    assert not [k for k in got if ".tmp" in k]
    for p in (tmp_path / "faulty").rglob("*.jpg"):
        assert decode_tile(p.read_bytes(), 256) is not None


def test_retries_are_bounded(tmp_path):
    with TileServer(jpeg_provider(), "jpg", faults=FaultConfig(fail_rate=1.0)) as srv:
        report, _ = fetch_all(srv.url_template, tmp_path, policy=RetryPolicy(max_attempts=3, base_delay_s=0.0))
        assert srv.log.requests == 3 * len(TILES)
    assert len(report.failed) == len(TILES) and "gave up after 3 attempts" in report.failed[0][1]
    assert not list(tmp_path.rglob("*.jpg"))


def test_auth_error_stops_at_once_and_token_never_leaks(tmp_path, caplog):
    token = "sk.FAKE-SECRET-TOKEN-1234567890"
    from tests.loopback import LoopbackServer

    with LoopbackServer(lambda m, p, b: (403, {"Content-Type": "text/plain"}, b"forbidden")) as srv:
        template = srv.url + "/v4/mapbox.satellite/{z}/{x}/{y}.jpg90?access_token=" + token
        caplog.set_level(logging.DEBUG)
        provider = open_tile_provider(template, cache_root=tmp_path)
        with pytest.raises(AuthError) as exc:
            provider.prefetch(TILES)
        assert len(srv.requests) <= 8 < len(TILES)  # at most the requests already in flight (8 workers)
    assert token not in str(exc.value) and "REDACTED" in str(exc.value)
    assert token not in caplog.text
    assert token not in provider.name and token not in provider.label
    for p in tmp_path.rglob("*"):
        assert token not in str(p)


def test_token_absent_from_cli_output_logs_and_cache(tmp_path):
    token = "pk.FAKE-TOKEN-abcdef"
    with TileServer(TileProvider("c", "c", 256, "png", coordinate_tile_png), "png") as srv:
        template = srv.url_template + "?access_token=" + token
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "smartmodel.cli",
                "sat",
                "crop",
                "--source",
                template,
                "--lat",
                "30.2866",
                "--lon",
                "-97.7448",
                "--heading-enu-deg",
                "90",
                "--out",
                tmp_path / "crop.png",
                "--cache-dir",
                tmp_path / "cache",
            ],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONWARNINGS": "ignore"},
        )
    assert r.returncode == 0, r.stderr
    assert token not in r.stdout + r.stderr
    files = list((tmp_path / "cache").rglob("*"))
    assert files and all(token not in str(p) for p in files)
    assert all(token.encode() not in p.read_bytes() for p in files if p.is_file())


def test_cache_only_mode(tmp_path):
    src = XYZTemplateSource("http://127.0.0.1:9/{z}/{x}/{y}.jpg")
    fetcher = TileFetcher(src, TileCache(tmp_path, src.name, "jpg"), cache_only=True)
    with pytest.raises(CacheMissError, match="cache-only"):
        fetcher.get(TILES[0])


def test_corrupt_cache_entry_is_dropped_and_refetched(tmp_path):
    with TileServer(jpeg_provider(), "jpg") as srv:
        report, src = fetch_all(srv.url_template, tmp_path)
        cache = TileCache(tmp_path, src.name, "jpg")
        p = cache.path_for(TILES[0])
        p.write_bytes(p.read_bytes()[:100])
        assert cache.get(TILES[0]) is None and cache.stats.corrupt_dropped == 1
        fetcher = TileFetcher(src, cache, rate_limit_rps=0)
        assert decode_tile(fetcher.get(TILES[0]), 256) is not None


def test_rate_limiter_spacing():
    t = [0.0]
    slept = []
    lim = RateLimiter(10.0, clock=lambda: t[0], sleep=slept.append)
    for _ in range(5):
        lim.acquire()
    assert slept == pytest.approx([0.1, 0.2, 0.3, 0.4])


def test_template_placeholders():
    t = TileId(20, 246213, 427001)
    src = XYZTemplateSource("https://{s}.example.com/{z}/{x}/{-y}/{q}.png", subdomains=("a", "b"))
    url = src.url_for(t)
    sub = "ab"[(t.x + t.y) % 2]
    assert url == f"https://{sub}.example.com/20/246213/{2**20 - 1 - 427001}/{mercantile.quadkey(t.x, t.y, t.z)}.png"
    assert quadkey(t) == mercantile.quadkey(t.x, t.y, t.z)
    assert src.ext == "png"
    m = mapbox_source(hires=True, token="pk.x")
    assert m.tile_size_px == 512 and "@2x.jpg90" in m.template and "pk.x" not in m.name
    with pytest.raises(AuthError, match="MAPBOX_ACCESS_TOKEN"):
        mapbox_source(token="")


def test_mbtiles_rows_are_tms_and_folder_source(tmp_path):
    tiles = {t: coordinate_tile_png(t) for t in TILES[:4]}
    write_mbtiles(tmp_path / "t.mbtiles", tiles, fmt="png")
    mb = MBTilesSource(tmp_path / "t.mbtiles")
    for t, data in tiles.items():
        assert mb.read(t) == data
        (tmp_path / "f" / str(t.z) / str(t.x)).mkdir(parents=True, exist_ok=True)
        (tmp_path / "f" / str(t.z) / str(t.x) / f"{t.y}.png").write_bytes(data)
    folder = FolderSource(tmp_path / "f")
    assert folder.ext == "png" and folder.read(TILES[1]) == tiles[TILES[1]]
    import sqlite3

    rows = sqlite3.connect(tmp_path / "t.mbtiles").execute("SELECT tile_row FROM tiles").fetchall()
    assert {r[0] for r in rows} == {2**20 - 1 - t.y for t in tiles}


def test_tiles_serve_cli_prints_template_first(tmp_path):
    for t in TILES[:2]:
        (tmp_path / str(t.z) / str(t.x)).mkdir(parents=True, exist_ok=True)
        (tmp_path / str(t.z) / str(t.x) / f"{t.y}.png").write_bytes(coordinate_tile_png(t))
    proc = subprocess.Popen(
        [sys.executable, "-m", "smartmodel.cli", "tiles", "serve", tmp_path, "--port", "0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("http://127.0.0.1:") and line.endswith("/{z}/{x}/{y}.png")
        t = TILES[1]
        r = requests.get(line.format(z=t.z, x=t.x, y=t.y), timeout=5)
        assert r.status_code == 200 and r.content == coordinate_tile_png(t) and r.headers["Content-Type"] == "image/png"
        assert requests.get(line.format(z=1, x=0, y=0), timeout=5).status_code == 404
    finally:
        proc.terminate()
        proc.wait(5)
