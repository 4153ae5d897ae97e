"""Routes and route-prior files without a model: the three route formats, bad routes (one line each), poses along
a route, the file's one-record reads, and lookups between and far from poses (the warp against hand-made
features), all without torch."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from smartdata.errors import SmartDataError
from smartdata.route.local_frame import LocalFrame
from smartdata.route.poses import sample_poses
from smartdata.route.route_input import RouteError, read_route
from smartmodel.errors import DataError
from smartmodel.inference.route_file import RouteFile, RouteFileWriter
from smartmodel.inference.route_lookup import NoPriorNearby, RoutePriors

LAT0, LON0 = 30.29, -97.70
D, H, W = 3, 20, 10  # a 5 m grid over the 100 m × 50 m region


def _east_route(length_m: float = 200.0, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Points along a straight line due (grid) east of (LAT0, LON0)."""
    f = LocalFrame(LAT0, LON0)
    lat, lon = f.to_wgs84(np.linspace(0, length_m, n), np.zeros(n))
    return np.asarray(lat), np.asarray(lon)


def test_gpx_geojson_and_csv_give_the_same_route(tmp_path):
    lat, lon = _east_route()
    pts = "".join(f'<trkpt lat="{a:.9f}" lon="{o:.9f}"><ele>1</ele></trkpt>' for a, o in zip(lat, lon))
    (tmp_path / "r.gpx").write_text(
        f'<?xml version="1.0"?><gpx xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>{pts}</trkseg></trk></gpx>'
    )
    feature = {"type": "Feature", "geometry": {"type": "LineString", "coordinates": np.stack([lon, lat], 1).tolist()}}
    (tmp_path / "r.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    (tmp_path / "r.csv").write_text(
        "lat,lon,lateral_offset_m\n" + "".join(f"{a:.12f},{o:.12f},1.5\n" for a, o in zip(lat, lon))
    )
    routes = [read_route(tmp_path / n) for n in ("r.gpx", "r.geojson", "r.csv")]
    for r in routes:
        np.testing.assert_allclose(r.lat_deg, lat, atol=1e-9)
        np.testing.assert_allclose(r.lon_deg, lon, atol=1e-9)
    assert routes[2].lateral_offset_m.tolist() == [1.5] * 5 and not routes[0].lateral_offset_m.any()


def test_poses_every_spacing_with_the_route_heading_and_a_lateral_offset(tmp_path):
    lat, lon = _east_route(200.0)
    (tmp_path / "r.csv").write_text("".join(f"{a:.12f},{o:.12f}\n" for a, o in zip(lat, lon)))  # no header
    poses = sample_poses(read_route(tmp_path / "r.csv"), spacing_m=10.0, lateral_offset_m=2.0)
    assert len(poses) == 21 and poses.length_m == pytest.approx(200.0)
    assert poses.s_m[-1] == pytest.approx(200.0, abs=1e-6)
    # grid east, 2 m to the left (grid north); the ENU heading differs from the grid's by the convergence
    x, y = LocalFrame(LAT0, LON0).to_local(poses.lat_deg, poses.lon_deg)
    np.testing.assert_allclose(np.diff(x), 10.0, atol=1e-3)
    np.testing.assert_allclose(y, 2.0, atol=5e-3)  # the route's own frame is centred 100 m east: γ differs by 1e-5
    np.testing.assert_allclose(poses.heading_local_rad, 0.0, atol=1e-4)
    assert abs(poses.heading_enu_rad[0]) < math.radians(0.2)


BAD = [
    ("empty.geojson", '{"type": "LineString", "coordinates": []}', "no points"),
    ("one.csv", "lat,lon\n30.29,-97.7\n", "at least two distinct points"),
    ("dup.csv", "lat,lon\n30.29,-97.7\n30.29,-97.7\n", "at least two distinct points"),
    ("lat95.csv", "lat,lon\n30.29,-97.7\n95.0,-97.7\n", "point 1: latitude 95.0"),
    ("nan.gpx", '<gpx><trk><trkseg><trkpt lat="nan" lon="1"/><trkpt lat="1" lon="1"/></trkseg></trk></gpx>', "point 0"),
    ("text.csv", "lat,lon\n30.29,abc\n", "CSV line 2"),
    ("poly.geojson", '{"type": "Polygon", "coordinates": []}', "not a LineString"),
    ("bad.kml", "<kml/>", "unknown route format"),
    # a figure of eight: 0 → 100 m east → up → back west across the first leg's line → down across it again
    ("loop.csv", "lat,lon\n" + "".join(f"{a:.12f},{o:.12f}\n" for a, o in zip(*LocalFrame(LAT0, LON0).to_wgs84(
        np.array([0.0, 100.0, 100.0, 50.0, 50.0]), np.array([0.0, 0.0, 50.0, 50.0, -50.0])))), "crosses itself"),
]  # fmt: skip


@pytest.mark.parametrize("name,text,expected", BAD, ids=[b[0] for b in BAD])
def test_bad_routes_get_one_line_naming_the_problem(tmp_path, name, text, expected):
    (tmp_path / name).write_text(text)
    with pytest.raises(RouteError) as exc:
        read_route(tmp_path / name)
    msg = str(exc.value)
    assert expected in msg and name in msg and "\n" not in msg and isinstance(exc.value, SmartDataError)


def _route_file(path, feature_dtype="int8", stride=1, compression="zlib", spacing_m=20.0):
    """Poses every 20 m due east; pose k's features: channel 0 = ego x of the cell, 1 = ego y, 2 = k; one lane per
    pose along its x axis."""
    r, c = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    frame = LocalFrame(LAT0, LON0)
    writer = RouteFileWriter(path, feature_dtype, compression, stride)
    for k in range(6):
        x = k * spacing_m
        lat, lon = frame.to_wgs84(x, 0.0)
        feats = np.stack([50 - r * 5.0, 25 - c * 5.0, np.full((H, W), float(k))]).astype(np.float32)
        lane = np.stack([np.linspace(-40, 40, 11), np.zeros(11), np.zeros(11)], 1)[None].astype(np.float32)
        pose = dict(pose_index=k, s_m=x, lat_deg=float(lat), lon_deg=float(lon), x_m=x, y_m=0.0,
                    heading_local_rad=0.0, lateral_offset_m=0.0,
                    heading_enu_rad=frame.heading_enu_rad(0.0, float(lat), float(lon)))  # fmt: skip
        writer.add(pose, lane, np.array([0.9], np.float32), np.zeros((1, 1), np.float32), feats)
    footer = {
        "route": {"name": "east.csv", "route_id": "abcd1234", "length_m": 100.0, "spacing_m": spacing_m},
        "local_frame": {"lat0_deg": LAT0, "lon0_deg": LON0},
        "grid": {"bev_h": H, "bev_w": W, "x_max_m": 50.0, "y_max_m": 25.0},
    }
    return writer.close(footer)


def test_a_record_is_read_without_reading_the_file(tmp_path):
    size = _route_file(tmp_path / "r.srp")
    with RouteFile(tmp_path / "r.srp") as f:
        assert len(f) == 6 and f.size == size and f.frame_id(2) == "abcd1234_00002"
        rec = f.record(3)
        row = f.poses[3]
        assert row["lanes_nbytes"] + row["features_nbytes"] < size / 4  # one pose's bytes, not the file's
        np.testing.assert_allclose(rec.features_f32()[2], 3.0, atol=3 / 127)  # int8, scale per channel
        assert f.record(3, features=False).features is None
    (tmp_path / "cut.srp").write_bytes((tmp_path / "r.srp").read_bytes()[:-5])
    with pytest.raises(DataError, match="truncated"):
        RouteFile(tmp_path / "cut.srp")


@pytest.mark.parametrize("feature_dtype,stride", [("int8", 1), ("float16", 1), ("int8", 2)])
def test_lookup_between_poses_returns_the_warped_neighbour(tmp_path, feature_dtype, stride):
    _route_file(tmp_path / "r.srp", feature_dtype, stride)
    frame = LocalFrame(LAT0, LON0)
    with RoutePriors.open(tmp_path / "r.srp") as rp:
        # 7 m past pose 2 (x = 47 m), 1 m to the left, heading 90° to the left of the route
        lat, lon = frame.to_wgs84(47.0, 1.0)
        heading = frame.heading_enu_rad(math.pi / 2, float(lat), float(lon))
        p = rp.at(float(lat), float(lon), heading)
        assert p.frame_id == "abcd1234_00002" and p.distance_m == pytest.approx(math.hypot(7, 1), abs=1e-3)
        # pose 2 (local (40, 0), heading 0) is taken although turned 90° from the query: no aligned pose is near.
        # Its lane (x_P, 0) → local (40 + x_P, 0) → query frame R(−90°)(w − (47, 1)): x_E = −1, y_E = −(40 + x_P − 47)
        pts = p.lane_points[0]
        np.testing.assert_allclose(pts[:, 0], -1.0, atol=1e-4)
        np.testing.assert_allclose(pts[:, 1], -(40 + np.linspace(-40, 40, 11) - 47), atol=1e-4)
        # every valid cell holds the pose-2 ego coordinates of its own centre (channels 0, 1 are linear in x, y)
        h, w = rp.grid_hw
        r, c = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
        xe, ye = 50 - r * 5.0, 25 - c * 5.0
        xp, yp = 47 + (-ye) - 40, 1 + xe  # R(90°): local = (47 − y_E, 1 + x_E); pose 2 sits at local (40, 0)
        inside = (np.abs(xp) <= 50) & (np.abs(yp) <= 25)
        np.testing.assert_array_equal(p.valid, inside)
        tol = 0.5 if feature_dtype == "int8" else 0.05
        edge = (np.abs(xp) < 50 - 2.5 * stride) & (np.abs(yp) < 25 - 2.5 * stride)  # bilinear clamps at the border
        np.testing.assert_allclose(p.features[0][edge], xp[edge], atol=tol)
        np.testing.assert_allclose(p.features[1][edge], yp[edge], atol=tol)
        assert (p.features[:, ~p.valid] == 0).all() and np.allclose(p.features[2][p.valid], 2.0, atol=0.05)
        # at a pose itself the prior is the stored one, all cells valid
        row = rp.file.poses[4]
        q = rp.at(float(row["lat_deg"]), float(row["lon_deg"]), float(row["heading_enu_rad"]))
        assert q.distance_m < 1e-6 and q.valid.all()
        if stride == 1:
            np.testing.assert_allclose(q.features, rp.file.record(4).features_f32(), atol=1e-5)


def test_a_pose_far_from_the_route_gets_no_prior_within_n_m(tmp_path):
    _route_file(tmp_path / "r.srp")
    lat, lon = LocalFrame(LAT0, LON0).to_wgs84(50.0, 300.0)
    with RoutePriors.open(tmp_path / "r.srp", max_distance_m=25.0) as rp:
        with pytest.raises(NoPriorNearby, match=r"no prior within 25 m of lat .*pose \(abcd1234_0000\d.* 300 m away"):
            rp.at(float(lat), float(lon), 0.0)
        assert rp.at(float(lat), float(lon), 0.0, max_distance_m=400.0).valid.sum() == 0  # allowed, all outside


def test_the_lane_graph_lookup_needs_no_torch(tmp_path):
    _route_file(tmp_path / "r.srp")
    code = (
        "import sys; from smartmodel.inference.route_lookup import RoutePriors; "
        f"rp = RoutePriors.open({str(tmp_path / 'r.srp')!r}); row = rp.file.poses[1]; "
        "p = rp.at(float(row['lat_deg']), float(row['lon_deg']), float(row['heading_enu_rad']), features=False); "
        "print(p.frame_id, len(p.lane_set()), 'torch' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["abcd1234_00001", "1", "False"]
