"""``smart hdmap info | frames | lanegraph | show`` through typer's CliRunner."""

from __future__ import annotations

import json
import math

import cv2
import pytest
from typer.testing import CliRunner

from smartdata.cli.hdmap_cmd import app
from smartdata.errors import ConfigError
from smartdata.hdmap.errors import HDMapError
from tests.hdmap_fixtures.opendrive_fixture import write_opendrive
from tests.smartdata.hdmap.test_hdmap_readers import KASHIWA

runner = CliRunner()


def _json(args):
    r = runner.invoke(app, args)
    assert r.exit_code == 0, (r.output, r.exception)
    return json.loads(r.output)


def test_info_json():
    d = _json(["info", str(KASHIWA), "--json"])
    assert set(d) == {"format", "lanes", "lane_km", "successors", "bbox_lonlat", "crs"}
    assert (d["format"], d["lanes"], d["successors"]) == ("lanelet2", 77, 93)
    assert d["lane_km"] == pytest.approx(1.6545, abs=1e-3) and len(d["bbox_lonlat"]) == 4


def test_lanegraph_by_pose_and_by_frames_file(tmp_path):
    frames = _json(["frames", str(KASHIWA), "--json"])
    assert frames and all(f["kind"] == "hdmap_drive" for f in frames)
    (tmp_path / "frames.json").write_text(json.dumps(frames))
    f = frames[3]
    frames_file = str(tmp_path / "frames.json")
    by_file = _json(["lanegraph", str(KASHIWA), "--frames", frames_file, "--frame-id", f["frame_id"], "--json"])
    assert by_file["frame_id"] == f["frame_id"]
    assert set(by_file) == {"frame_id", "lane_centerline", "topology_lclc"}
    assert all(len(ln["points"]) == 11 for ln in by_file["lane_centerline"])
    by_pose = _json(
        [
            "lanegraph",
            str(KASHIWA),
            "--lat",
            repr(f["lat_deg"]),
            "--lon",
            repr(f["lon_deg"]),
            "--heading-enu-deg",
            repr(math.degrees(f["heading_enu_rad"])),
            "--json",
        ]
    )
    assert len(by_pose["lane_centerline"]) == len(by_file["lane_centerline"])
    a = sorted(ln["points"][0] for ln in by_pose["lane_centerline"])
    b = sorted(ln["points"][0] for ln in by_file["lane_centerline"])
    assert all(abs(p - q) < 0.01 for u, v in zip(a, b) for p, q in zip(u[:2], v[:2]))
    r = runner.invoke(app, ["lanegraph", str(KASHIWA), "--frames", str(tmp_path / "frames.json")])
    assert isinstance(r.exception, ConfigError) and "--frame-id" in str(r.exception)
    r = runner.invoke(app, ["lanegraph", str(KASHIWA), "--lat", "35.9"])
    assert isinstance(r.exception, ConfigError)


def test_show_writes_a_png(tmp_path):
    p = write_opendrive(tmp_path / "f.xodr")
    r = runner.invoke(app, ["show", str(p), "--out", str(tmp_path / "map.png"), "--size-px", "600"])
    assert r.exit_code == 0, r.exception
    img = cv2.imread(str(tmp_path / "map.png"))
    assert img is not None and max(img.shape[:2]) <= 601 and (img > 200).any()


def test_bad_map_is_an_hdmap_error(tmp_path):
    p = tmp_path / "bad.xodr"
    p.write_text("<OpenDRIVE><header>")
    r = runner.invoke(app, ["info", str(p)])
    assert isinstance(r.exception, HDMapError) and str(p) in str(r.exception)
