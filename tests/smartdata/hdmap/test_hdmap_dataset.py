"""HD maps beyond AV2 as training data: Lanelet2 / OpenDRIVE / Apollo files in ``[inputs] roots``.

Real Karlsruhe Lanelet2 map → drive frames → derived SD + simulated imagery → shards → geo-disjoint split →
``smart train`` (a few steps) → ``smart predict`` → ``smart eval``; and a roots list mixing a good map with
malformed ones, each skipped with one line naming the file and the problem.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import shapely

from smartdata.dataset.inputs import HDMapInput, discover_build_inputs
from smartdata.dataset.pipeline_config import load_pipeline
from smartdata.dataset.splits import footprints_from_path
from smartdata.hdmap.detect import read_hd_map
from smartdata.hdmap.drive_frames import DriveSamplingConfig, sample_drive_frames
from smartdata.shards.reader import DatasetReader
from tests.conftest import AV2_SDPP, smart
from tests.hdmap_fixtures import apollo_fixture, opendrive_fixture
from tests.smartdata.hdmap.test_hdmap_readers import KARLSRUHE, KASHIWA

TINY_TRAIN = """[model]
config = "smart_tiny"
[model.overrides]
image_h = 100
image_w = 50
[train]
batch_size = 2
max_steps = 3
warmup_steps = 1
log_every = 1
ckpt_every = 3
num_workers = 0
val_split = "val"
"""


def _pipeline(path: Path, roots: list[Path], cache: Path, drive: str, sd: str = '"derived"', extra: str = "") -> Path:
    roots_toml = ", ".join(f'"{r}"' for r in roots)
    path.write_text(f"""
[dataset]
name = "hdmaps"
cache_root = "{cache}"
[inputs]
roots = [{roots_toml}]
[sampling]
drive = {drive}
[sd]
source = {sd}
[imagery]
source = "simulated"
zoom = 19
[output]
inputs_per_task = 1
row_group_rows = 8
{extra}
""")
    return path


def test_karlsruhe_lanelet2_to_dataset_split_train_predict_eval(tmp_path):
    pipe = _pipeline(
        tmp_path / "p.toml",
        [KARLSRUHE],
        tmp_path / "cache",
        "{spacing_m = 40, both_directions = true, max_frames = 30}",
    )
    ds = tmp_path / "ds"
    r = smart("dataset", "build", pipe, "--out", ds, "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    reader = DatasetReader(ds)
    rows = list(reader.iter_rows(columns=None))
    lane_map = read_hd_map(KARLSRUHE)
    assert len(rows) == 30 and reader.manifest["counts"]["frames_skipped"] == 0
    source = f"lanelet2:sha256:{lane_map.sha256}"
    for row in rows:
        assert row["city"] == "HDMAP" and row["scenario_id"] == lane_map.sha8 and row["timestamp_ns"] == 0
        assert row["frame_id"].startswith(f"{lane_map.sha8}_")
        assert row["map_source"] == source and row["simulated"] is True
        assert row["sd_source"] == f"simulated:derived-from-hdmap:lanelet2:{lane_map.sha8}"
        assert row["sat_source"].startswith("simulated:smart-sim-imagery:hdmap-11561c76-")
        lat, lon = lane_map.georef.local_to_wgs84(row["city_x_m"], row["city_y_m"])  # city_* = the map's frame
        assert (float(lat), float(lon)) == pytest.approx((row["lat_deg"], row["lon_deg"]), abs=1e-9)
        enu = lane_map.georef.local_heading_to_enu(row["city_heading_rad"], row["lat_deg"], row["lon_deg"])
        assert math.isclose(enu, row["heading_enu_rad"], abs_tol=1e-9)
    # a pose on a lane sees that lane (ego frame, through the origin) and the rendered road is asphalt-grey
    ego = shapely.Point(0.0, 0.0)
    assert all(
        min(shapely.LineString(np.asarray(lp)[:, :2]).distance(ego) for lp in row["lane_points"]) < 0.5 for row in rows
    )
    assert sum(_asphalt_at_ego(row["sat_jpeg"]) for row in rows) >= 0.8 * len(rows)  # imagery registered to the map
    assert all(row["sd_points"] for row in rows)
    files = reader.manifest["sources"]["hd_maps"]["files"]
    assert [f["map_source"] for f in files] == [source] and files[0]["frames"] == 30
    assert files[0]["licence"] == {
        "file": "LICENSE",
        "first_line": "Copyright 2018 FZI Forschungszentrum Informatik",
        "text": None,
    }
    assert reader.manifest["sources"]["sd"]["simulated"] is True
    # frame ids are stable: sampling again in this process (another hash seed) gives the build's frames
    drive = DriveSamplingConfig(40.0, True, 30)
    assert sorted(f.frame_id for f in sample_drive_frames(lane_map, drive)) == sorted(x["frame_id"] for x in rows)

    # geo-disjoint split: footprints placed by lat/lon in UTM 32N agree with the map's own metric frame
    fps = {f.frame_id: f for f in footprints_from_path(ds)}
    assert {f.city for f in fps.values()} == {"HDMAP:UTM32N"}
    by_id = {x["frame_id"]: x for x in rows}
    ids = sorted(fps)
    utm = np.array([[fps[i].x_m, fps[i].y_m] for i in ids])
    local = np.array([[by_id[i]["city_x_m"], by_id[i]["city_y_m"]] for i in ids])
    d_utm = np.hypot(*(utm[:, None] - utm[None]).transpose(2, 0, 1))
    d_local = np.hypot(*(local[:, None] - local[None]).transpose(2, 0, 1))
    assert np.allclose(d_utm, d_local, rtol=2e-3, atol=0.05)
    turn = [math.remainder(fps[i].heading_rad - by_id[i]["city_heading_rad"], math.tau) for i in ids]
    assert max(turn) - min(turn) < math.radians(0.05) and abs(np.mean(turn)) < math.radians(1.0)
    r = smart("dataset", "split", ds, "--geo-disjoint", "--cell-m", "250", "--val", "0.3")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["overlapping_train_eval_pairs"] == 0 and report["frames"]["train"] and report["frames"]["val"]
    assert report["min_train_val_footprint_distance_m"] > 0

    (tmp_path / "t.toml").write_text(TINY_TRAIN)
    r = smart("train", tmp_path / "t.toml", "--data", ds, "--out", tmp_path / "run", "--workers", "1")
    assert r.returncode == 0, r.stderr
    steps = [json.loads(x)["step"] for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert max(steps) == 3
    r = smart("predict", tmp_path / "run", "--data", ds, "--split", "val", "--out", tmp_path / "p.json")
    assert r.returncode == 0, r.stderr
    pred = json.loads((tmp_path / "p.json").read_text())
    assert sorted(pred) == sorted(json.loads((ds / "splits.json").read_text())["val"])
    r = smart("eval", "--gt", ds, "--split", "val", "--pred", tmp_path / "p.json", "--json")
    assert r.returncode == 0, r.stderr
    metrics = json.loads(r.stdout)
    assert 0 <= metrics["DET_l"] <= 1 and 0 <= metrics["TOP_ll"] <= 1


def _asphalt_at_ego(jpeg: bytes) -> bool:
    """The crop's centre (the ego, on a lane) is grey asphalt, not grass (green) or a roof."""
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    h, w = img.shape[:2]
    rgb = np.median(img[h // 2 - 3 : h // 2 + 3, w // 2 - 3 : w // 2 + 3].reshape(-1, 3).astype(float), axis=0)
    return bool(np.ptp(rgb) < 15 and 55 < rgb.mean() < 125)


def _bad_maps(folder: Path) -> dict[Path, str]:
    """Malformed maps and the problem each must be skipped with."""
    folder.mkdir(parents=True)
    truncated = folder / "truncated.osm"
    truncated.write_bytes(KARLSRUHE.read_bytes()[:200_000])
    nogeo = opendrive_fixture.write_opendrive(folder / "nogeo.xodr", geo_reference=None)
    lane = apollo_fixture._id(1, "empty") + apollo_fixture.f_enum(12, apollo_fixture.CITY_DRIVING)
    empty_lane = folder / "base_map.bin"
    empty_lane.write_bytes(apollo_fixture.apollo_map_bytes() + apollo_fixture.f_bytes(4, lane))
    not_map = folder / "sim_map.bin"
    not_map.write_bytes(b"\x08\x96\x01 not a protobuf map \xff\xfe")
    return {
        truncated: "malformed or truncated Lanelet2 XML",
        nogeo: "the header has no <geoReference>",
        empty_lane: "lane 'empty' has no geometry",
        not_map: "not an HD map",
    }


def test_malformed_maps_are_skipped_with_their_reason_and_the_good_map_builds(tmp_path):
    good_dir = tmp_path / "kashiwa"
    shutil.copytree(KASHIWA.parent, good_dir)
    good = good_dir / KASHIWA.name
    bad = _bad_maps(tmp_path / "bad")
    listed = tmp_path / "listed_by_name.xodr"  # a file listed by name is an input whatever its suffix says
    listed.write_bytes(b"<?xml version='1.0'?><gpx><trk/></gpx>")
    bad[listed] = "root is <gpx>"
    pipe = _pipeline(
        tmp_path / "p.toml", [good, tmp_path / "bad", listed], tmp_path / "cache", "{spacing_m = 60, max_frames = 6}"
    )
    ds = tmp_path / "ds"
    r = smart("dataset", "build", pipe, "--out", ds, "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    manifest = DatasetReader(ds).manifest
    assert manifest["counts"]["frames"] == 6 and manifest["counts"]["inputs"] == 6
    assert manifest["counts"]["inputs_skipped"] == len(bad)
    skipped = {s["input"]: s["reason"] for s in manifest["skipped"] if s["frame_id"] is None}
    assert set(skipped) == {str(p) for p in bad}
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("skipped input ")]
    assert len(lines) == len(bad)
    for path, problem in bad.items():
        assert skipped[str(path)].startswith(f"{path}: ") and problem in skipped[str(path)]
        assert any(str(path) in ln and problem in ln for ln in lines), (path, lines)
    files = manifest["sources"]["hd_maps"]["files"]
    assert [f["input"] for f in files] == [str(good)] and files[0]["format"] == "lanelet2"
    note = files[0]["licence"]
    assert note["file"] == "NOTICE" and note["text"] == (good_dir / "NOTICE").read_text().strip()
    assert note["first_line"].startswith("Source: GitHub tier4/scenario_simulator_v2")

    # a tile source given by path (as any XYZ / MBTiles / folder source) crops the same pixels for these frames
    tiles = next((tmp_path / "cache" / "sim_imagery").glob("hdmap-*"))
    by_path = pipe.read_text().replace('source = "simulated"', f'source = "{tiles}"')
    r = smart(
        "dataset",
        "build",
        _write(tmp_path / "tiles.toml", by_path),
        "--out",
        tmp_path / "ds2",
        "--workers",
        "1",
        "--no-preview",
    )
    assert r.returncode == 0, r.stderr
    first = {x["frame_id"]: x for x in DatasetReader(ds).iter_rows(columns=["frame_id", "sat_jpeg"])}
    second = list(DatasetReader(tmp_path / "ds2").iter_rows(columns=["frame_id", "sat_jpeg", "sat_source"]))
    assert sorted(first) == sorted(x["frame_id"] for x in second)
    assert all(first[x["frame_id"]]["sat_jpeg"] == x["sat_jpeg"] for x in second)
    assert all(x["sat_source"].startswith("simulated:") for x in second)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_folder_walk_finds_maps_by_suffix_and_leaves_av2_folders_alone(tmp_path):
    shutil.copytree(AV2_SDPP / sorted(p.name for p in AV2_SDPP.iterdir() if p.is_dir())[0], tmp_path / "sc")
    shutil.copy(KASHIWA, tmp_path / "maps.osm")
    (tmp_path / "notes.txt").write_text("not a map")
    found = discover_build_inputs(tmp_path)
    assert [type(i).__name__ for i in found] == ["AV2Input", "HDMapInput"]  # the scenario's SD .osm is no input
    assert found[1] == HDMapInput(tmp_path / "maps.osm")
    assert discover_build_inputs(KARLSRUHE) == [HDMapInput(KARLSRUHE)]


@pytest.mark.parametrize(
    "drive, sd, problem",
    [
        ("{spacing = 10}", '"derived"', "unknown key(s) ['spacing']"),
        ("{spacing_m = true}", '"derived"', "drive.spacing_m must be a number >= 1"),
        ("{spacing_m = 0.5}", '"derived"', "drive.spacing_m must be a number >= 1"),
        ("{both_directions = 1}", '"derived"', "both_directions must be true or false"),
        ("{max_frames = -1}", '"derived"', "max_frames must be an integer >= 0"),
        ("10", '"derived"', "[sampling] drive must be a table"),
    ],
)
def test_drive_table_is_validated(tmp_path, drive, sd, problem):
    pipe = _pipeline(tmp_path / "p.toml", [KASHIWA], tmp_path / "cache", drive, sd)
    r = smart("dataset", "plan", pipe)
    assert r.returncode == 2 and problem in r.stderr and str(pipe) in r.stderr, r.stderr


@pytest.mark.parametrize(
    "roots, sd, problem",
    [
        ([AV2_SDPP], '"derived"', "[sampling] drive synthesises frames for HD-map inputs"),
        ([KASHIWA], '"per-input"', '[sd] source = "per-input" reads the OSM file of each AV2 folder'),
    ],
)
def test_settings_that_do_not_suit_the_inputs_stop_the_build(tmp_path, roots, sd, problem):
    pipe = _pipeline(tmp_path / "p.toml", roots, tmp_path / "cache", "{spacing_m = 20}", sd)
    r = smart("dataset", "build", pipe, "--out", tmp_path / "ds")
    assert r.returncode == 2 and problem in r.stderr, r.stderr
    assert not (tmp_path / "ds" / "manifest.json").exists()


def test_drive_settings_enter_the_fingerprint_only_when_given(tmp_path):
    base = _pipeline(tmp_path / "a.toml", [KASHIWA], tmp_path / "c", "{spacing_m = 10}")
    same = _pipeline(tmp_path / "b.toml", [KASHIWA], tmp_path / "c", "{spacing_m = 10.0, both_directions = true}")
    other = _pipeline(tmp_path / "c.toml", [KASHIWA], tmp_path / "c", "{spacing_m = 20}")
    assert load_pipeline(base).fingerprint() == load_pipeline(same).fingerprint() != load_pipeline(other).fingerprint()
    plain = tmp_path / "plain.toml"
    plain.write_text(base.read_text().replace("drive = {spacing_m = 10}", ""))
    assert load_pipeline(plain).drive is None
