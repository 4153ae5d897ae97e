"""Simulated worlds: the real readers, SD source and tile source consume them unchanged; rendered lane
markings fall on the HD lane boundaries (shifted by the world's georegistration offset); determinism."""

import hashlib
import json
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from smartdata.geo.georef import CityGeoref
from smartdata.tiles.tile_math import lonlat_to_global_px
from tests.conftest import smart


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    d = tmp_path_factory.mktemp("world") / "w"
    r = smart("sim", "city", "--seed", "3", "--size-m", "500", "--scenarios", "6", "--out", d)
    assert r.returncode == 0, r.stderr
    return d


def test_world_layout_and_labels(world):
    w = json.loads((world / "world.json").read_text())
    assert w["simulated"] is True and w["label"] == "simulated" and w["seed"] == 3
    assert 0 <= math.hypot(*w["imagery"]["georegistration_offset_m"]) <= 2.0
    assert len(list((world / "scenarios").iterdir())) == 6
    assert (world / "osm" / "world.osm.pbf").is_file() and list((world / "tiles" / "20").iterdir())
    m = json.loads((world / "map" / "log_map_archive_SIM_world.json").read_text())
    types = {l["lane_type"] for l in m["lane_segments"].values()}
    assert "VEHICLE" in types
    marks = {l["left_lane_mark_type"] for l in m["lane_segments"].values()} | {
        l["right_lane_mark_type"] for l in m["lane_segments"].values()
    }
    assert {"SOLID_WHITE", "DASHED_WHITE", "NONE"} <= marks
    assert any(l["is_intersection"] for l in m["lane_segments"].values())


def test_real_readers_consume_the_world(world, tmp_path):
    r = smart("av2", "frames", world / "scenarios", "--json", "--rate-hz", "0.5")
    assert r.returncode == 0, r.stderr
    frames = json.loads(r.stdout)
    assert len(frames) == 6 * 6 and {f["city"] for f in frames} == {"SIM"}
    w = json.loads((world / "world.json").read_text())
    assert abs(frames[0]["lat_deg"] - w["georeference"]["lat0_deg"]) < 0.01
    moving = json.loads(
        smart("av2", "frames", world / "scenarios", "--json", "--rate-hz", "10", "--drop-still-m", "0.5").stdout
    )
    assert len(moving) < 6 * 110  # some still periods
    (tmp_path / "frames.json").write_text(r.stdout)
    sd = smart("sd", "crop", world / "osm" / "world.osm.pbf", "--frames", tmp_path / "frames.json", "--json")
    assert sd.returncode == 0, sd.stderr
    assert sum(len(c["polylines"]) > 0 for c in json.loads(sd.stdout)) >= len(frames) * 0.9
    lg = smart("av2", "lanegraph", sorted((world / "scenarios").iterdir())[0], "--timestep", "30", "--json")
    assert lg.returncode == 0 and json.loads(lg.stdout)["lane_centerline"]
    server = subprocess.Popen(
        [sys.executable, "-m", "smartmodel.cli", "tiles", "serve", world / "tiles"], stdout=subprocess.PIPE, text=True
    )
    try:
        template = server.stdout.readline().strip()
        sat = smart(
            "sat",
            "crop",
            "--source",
            template,
            "--frames",
            tmp_path / "frames.json",
            "--out",
            tmp_path / "crops",
            "--cache-dir",
            tmp_path / "cache",
        )
        assert sat.returncode == 0, sat.stderr
    finally:
        server.terminate()
        server.wait(5)
    crops = sorted((tmp_path / "crops").glob("*.png"))
    assert len(crops) == len(frames)
    img = cv2.imread(str(crops[0]))
    assert img.shape == (500, 250, 3) and img.std() > 10


def _marking_hits(world, shift_m, bright=180):
    """Fraction of points on solid painted HD boundaries whose imagery pixel is bright paint."""
    from smartdata.geo.sim_world import ensure_sim_city

    ensure_sim_city(world)
    geo = CityGeoref.for_city("SIM")
    m = json.loads((world / "map" / "log_map_archive_SIM_world.json").read_text())
    pts = []
    for l in m["lane_segments"].values():
        for side in ("left", "right"):
            if l[f"{side}_lane_mark_type"] == "SOLID_WHITE":
                b = np.array([[p["x"], p["y"]] for p in l[f"{side}_lane_boundary"]])
                for a, c in zip(b[:-1], b[1:]):
                    n = max(2, int(np.linalg.norm(c - a) / 0.5))
                    pts.append(np.linspace(a, c, n))
    pts = np.concatenate(pts) + np.asarray(shift_m)
    lat, lon = geo.city_to_wgs84(pts[:, 0], pts[:, 1])
    gx, gy = lonlat_to_global_px(lon, lat, 20)
    hits = total = 0
    cache = {}
    for x, y in zip(gx, gy):
        tx, ty = int(x // 256), int(y // 256)
        if (tx, ty) not in cache:
            p = world / "tiles" / "20" / str(tx) / f"{ty}.jpg"
            cache[(tx, ty)] = cv2.imread(str(p)) if p.is_file() else None
        tile = cache[(tx, ty)]
        if tile is None:
            continue
        px = tile[int(y) % 256, int(x) % 256]
        total += 1
        hits += int(px.min() > bright)  # white paint; asphalt is ~90
    return hits / max(total, 1), total


def test_markings_fall_on_hd_boundaries_within_the_offset(world):
    offset = json.loads((world / "world.json").read_text())["imagery"]["georegistration_offset_m"]
    on, n = _marking_hits(world, offset)
    assert n > 1000
    assert on >= 0.45, on  # worn paint: not every sample is bright
    # registered wrongly by 1 m (diagonally, so across lines of any direction), the paint is missed
    for dx, dy in ((0.7, 0.7), (-0.7, 0.7), (0.7, -0.7), (-0.7, -0.7)):
        assert _marking_hits(world, (offset[0] + dx, offset[1] + dy))[0] < 0.3 * on
    if math.hypot(*offset) > 0.5:  # and the imagery does carry the world's offset
        assert _marking_hits(world, (0.0, 0.0))[0] < 0.6 * on


def test_same_seed_same_world(world, tmp_path):
    r = smart("sim", "city", "--seed", "3", "--size-m", "500", "--scenarios", "6", "--out", tmp_path / "w2")
    assert r.returncode == 0, r.stderr
    digest = lambda p: hashlib.sha256(p.read_bytes()).hexdigest()  # noqa: E731
    assert digest(world / "map" / "log_map_archive_SIM_world.json") == digest(
        tmp_path / "w2" / "map" / "log_map_archive_SIM_world.json"
    )
    tiles = sorted((world / "tiles").rglob("*.jpg"))[:5]
    for t in tiles:
        assert digest(t) == digest(tmp_path / "w2" / t.relative_to(world))
    for s in sorted((world / "scenarios").iterdir())[:2]:
        for f in s.iterdir():
            assert digest(f) == digest(tmp_path / "w2" / "scenarios" / s.name / f.name)


def test_world_dataset_rows_are_labelled_simulated(world, tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "smartmodel.cli",
            "dataset",
            "build",
            "pipeline.toml",
            "--out",
            tmp_path / "ds",
            "--workers",
            "1",
        ],
        capture_output=True,
        text=True,
        cwd=world,
    )
    assert r.returncode == 0, r.stderr
    from smartdata.shards.reader import DatasetReader

    rows = list(
        DatasetReader(tmp_path / "ds").iter_rows(columns=["frame_id", "sat_source", "simulated", "city", "lane_points"])
    )
    assert rows and all(
        x["simulated"] and x["sat_source"].startswith("simulated:") and x["city"] == "SIM" for x in rows
    )
