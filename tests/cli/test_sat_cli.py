"""``smart sat crop --frames``: one PNG per frame, named <frame_id>.png, in the BEV convention."""

import json
import subprocess
import sys

import cv2

from smartdata.tiles.loopback_server import TileServer
from tests.conftest import FORECAST_DIR
from tests.sat_fixtures import coordinate_provider


def test_crop_frames_file(tmp_path):
    frames = subprocess.run(
        [sys.executable, "-m", "smartmodel.cli", "av2", "frames", FORECAST_DIR, "--json", "--rate-hz", "0.5"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    (tmp_path / "frames.json").write_text(frames)
    with TileServer(coordinate_provider(), "png") as srv:
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "smartmodel.cli",
                "sat",
                "crop",
                "--source",
                srv.url_template,
                "--frames",
                tmp_path / "frames.json",
                "--out",
                tmp_path / "crops",
                "--cache-dir",
                tmp_path / "cache",
            ],
            capture_output=True,
            text=True,
        )
    assert r.returncode == 0, r.stderr
    ids = [f["frame_id"] for f in json.loads(frames)]
    assert sorted(p.stem for p in (tmp_path / "crops").glob("*.png")) == sorted(ids)
    img = cv2.imread(str(tmp_path / "crops" / f"{ids[0]}.png"))
    assert img.shape == (500, 250, 3)


def test_missing_source_is_one_line(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "smartmodel.cli",
            "sat",
            "crop",
            "--source",
            tmp_path / "nope",
            "--lat",
            "1",
            "--lon",
            "1",
            "--heading-enu-deg",
            "0",
            "--out",
            tmp_path / "x.png",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "nope" in r.stderr and len(r.stderr.strip().splitlines()) == 1
