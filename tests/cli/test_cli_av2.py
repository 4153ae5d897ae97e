"""``smart av2 frames`` / ``smart av2 lanegraph``: output shape and one-line errors on bad input."""

import json
import shutil

import pyarrow as pa
import pyarrow.parquet as pq

from tests.conftest import AV2, FORECAST_DIR, SENSOR_DIR, smart


def test_frames_json_2hz():
    r = smart("av2", "frames", FORECAST_DIR, "--json")
    assert r.returncode == 0, r.stderr
    frames = json.loads(r.stdout)
    assert [f["timestep"] for f in frames] == list(range(0, 110, 5))
    for key in (
        "frame_id",
        "scenario_id",
        "city",
        "city_x_m",
        "city_y_m",
        "city_heading_rad",
        "lat_deg",
        "lon_deg",
        "heading_enu_rad",
    ):
        assert key in frames[0]
    assert frames[0]["frame_id"] == "0a1e6f0a-1817-4a98-b02e-db8c9327d151_000"
    assert frames[0]["city"] == "ATX"


def test_frames_root_with_both_layouts_and_still_drop():
    frames = json.loads(smart("av2", "frames", AV2, "--json", "--rate-hz", "2").stdout)
    logs = [f for f in frames if f["timestamp_ns"] and f["timestep"] is None]
    assert logs and all(f["city"] == "PIT" for f in logs)
    moving = json.loads(smart("av2", "frames", AV2, "--json", "--rate-hz", "2", "--drop-still-m", "1.0").stdout)
    assert 0 < len(moving) < len(frames)


def test_lanegraph_json():
    r = smart("av2", "lanegraph", FORECAST_DIR, "--timestep", "55", "--json")
    assert r.returncode == 0, r.stderr
    g = json.loads(r.stdout)
    assert g["frame_id"].endswith("_055")
    n = len(g["lane_centerline"])
    assert n > 0 and len(g["topology_lclc"]) == n and all(len(row) == n for row in g["topology_lclc"])
    assert all(len(l["points"]) == 11 and len(l["points"][0]) == 3 for l in g["lane_centerline"])
    r = smart("av2", "lanegraph", SENSOR_DIR, "--timestamp-ns", "315973165872412940", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["frame_id"] == "adcf7d18-0510-35b0-a2fa-b4cea13a6d76_315973165872412940"


def _copy_scenario(tmp_path):
    dst = tmp_path / FORECAST_DIR.name
    shutil.copytree(FORECAST_DIR, dst)
    return dst


def _assert_one_line_error(r, *needles):
    assert r.returncode not in (0, 1), (r.returncode, r.stderr)
    lines = [l for l in r.stderr.strip().splitlines() if l]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def test_missing_folder(tmp_path):
    _assert_one_line_error(smart("av2", "frames", tmp_path / "nope"), "nope", "not found")


def test_missing_map(tmp_path):
    d = _copy_scenario(tmp_path)
    next(d.glob("log_map_archive_*.json")).unlink()
    _assert_one_line_error(smart("av2", "frames", d), d.name, "map")


def test_malformed_map_json(tmp_path):
    d = _copy_scenario(tmp_path)
    m = next(d.glob("log_map_archive_*.json"))
    m.write_text(m.read_text()[:5000])
    _assert_one_line_error(smart("av2", "frames", d), m.name, "malformed map JSON")


def test_malformed_parquet(tmp_path):
    d = _copy_scenario(tmp_path)
    p = next(d.glob("scenario_*.parquet"))
    p.write_bytes(p.read_bytes()[:1000])
    _assert_one_line_error(smart("av2", "frames", d), p.name, "malformed parquet")


def _rewrite_scenario(d, fn):
    p = next(d.glob("scenario_*.parquet"))
    t = pq.read_table(p)
    pq.write_table(fn(t), p)
    return p


def test_unknown_city(tmp_path):
    d = _copy_scenario(tmp_path)
    p = _rewrite_scenario(
        d, lambda t: t.set_column(t.column_names.index("city"), "city", pa.array(["gotham"] * t.num_rows))
    )
    _assert_one_line_error(smart("av2", "frames", d), p.name, "unknown city 'gotham'")


def test_empty_ego_track(tmp_path):
    d = _copy_scenario(tmp_path)
    import pyarrow.compute as pc

    p = _rewrite_scenario(d, lambda t: t.filter(pc.not_equal(t.column("track_id"), "AV")))
    _assert_one_line_error(smart("av2", "frames", d), p.name, "no ego track")


def test_debug_shows_traceback(tmp_path):
    r = smart("--debug", "av2", "frames", tmp_path / "nope")
    assert r.returncode != 0 and "Traceback" in r.stderr


def test_sensor_log_needs_timestamp():
    r = smart("av2", "lanegraph", SENSOR_DIR, "--timestep", "3")
    _assert_one_line_error(r, "--timestamp-ns")
