"""``smart priors route`` end to end, offline: a GeoJSON route along a simulated world's roads and a CSV route over
the real sample's Austin area (real OSM, imagery rendered from the HD map). The route file's lane graphs equal
``smart predict`` on the same poses (``--frames``), and so do DET_l / TOP_ll against the HD map; lookups between
poses return the warped neighbour, far from the route a clear "no prior within N m"; a bad route is one line."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from smartdata.geo.georef import CityGeoref
from smartdata.sd.osm_file import read_osm_file
from smartdata.sim.world import WorldParams, make_world
from smartmodel.evaluation.evaluate import evaluate
from smartmodel.evaluation.frame_data import LaneSet
from smartmodel.evaluation.shard_gt import gt_from_dataset
from smartmodel.inference.priors import SmartPrior
from smartmodel.inference.route_lookup import NoPriorNearby
from tests.conftest import AV2_SDPP, smart

TINY_TOML = """[model]
config = "smart_tiny"
[model.overrides]
image_h = 100
image_w = 50
register_imagery = false
[train]
batch_size = 2
max_steps = 2
warmup_steps = 1
log_every = 1
ckpt_every = 2
val_every = 100
split = "all"
val_split = ""
"""


@pytest.fixture(scope="module")
def world_run(tmp_path_factory):
    """A 400 m simulated world, its dataset and a smart_tiny run trained for two steps (weights, not quality)."""
    from rich.console import Console

    from smartdata.dataset.build import build_dataset
    from smartdata.dataset.pipeline_config import load_pipeline
    from smartmodel.train.run import train
    from smartmodel.train.train_config import load_train_config

    d = tmp_path_factory.mktemp("route")
    make_world(WorldParams(seed=5, size_m=400, scenarios=2), d / "w")
    build_dataset(load_pipeline(d / "w" / "pipeline.toml"), d / "ds", workers=1, console=Console(quiet=True))
    (d / "t.toml").write_text(TINY_TOML)
    train(load_train_config(d / "t.toml", num_workers=0), d / "ds", d / "run", progress=False)
    return d


def _route_file_lanes(prior) -> dict[str, LaneSet]:
    out = {}
    for i in range(len(prior)):
        rec, fid = prior.file.record(i, features=False), prior.file.frame_id(i)
        out[fid] = LaneSet.from_arrays(fid, rec.lane_points, rec.topology.astype(np.float32), rec.lane_confidence)
    return out


def _check_against_predict(prior, pred: dict, gt: dict[str, LaneSet]) -> dict:
    """The file's lanes equal ``smart predict``'s (its JSON rounds to 1 mm and 1e-4), and so do the metrics."""
    mine = _route_file_lanes(prior)
    assert sorted(mine) == sorted(pred) == sorted(gt)
    for fid, frame in pred.items():
        pts = np.array([lane["points"] for lane in frame["lane_centerline"]], np.float32)
        np.testing.assert_allclose(mine[fid].points, pts.reshape(mine[fid].points.shape), atol=1e-3)
        np.testing.assert_allclose(mine[fid].topology_lclc, np.array(frame["topology_lclc"]), atol=1e-3)
    theirs = {k: LaneSet.build(k, v["lane_centerline"], v["topology_lclc"], False) for k, v in pred.items()}
    a, b = evaluate(gt, mine), evaluate(gt, theirs)
    assert a.n_gt > 0 and abs(a.DET_l - b.DET_l) < 1e-3 and abs(a.TOP_ll - b.TOP_ll) < 1e-3
    return {"DET_l": (a.DET_l, b.DET_l), "TOP_ll": (a.TOP_ll, b.TOP_ll)}


def _check_lookups(prior) -> None:
    """Half-way between poses 2 and 3 the prior is one of them, warped; 2 km away there is none."""
    p2, p3 = prior.file.poses[2], prior.file.poses[3]
    lat, lon = (p2["lat_deg"] + p3["lat_deg"]) / 2, (p2["lon_deg"] + p3["lon_deg"]) / 2
    got = prior.at(float(lat), float(lon), float(p2["heading_enu_rad"]))
    gap = float(p3["s_m"] - p2["s_m"])
    assert got.frame_id in (prior.file.frame_id(2), prior.file.frame_id(3))
    assert got.distance_m == pytest.approx(gap / 2, abs=0.5)
    d, h, w = got.features.shape
    assert (d, h, w) == (64, 50, 25) and 0.8 < got.valid.mean() < 1.0 and not got.features[:, ~got.valid].any()
    rec = prior.file.record(got.pose_row)
    # the nearest pose's own lanes, moved by ≈ gap / 2 along x (the route is nearly straight between them)
    shift = got.lane_points[..., 0] - rec.lane_points[..., 0]
    assert abs(abs(float(np.median(shift))) - gap / 2) < 1.5
    with pytest.raises(NoPriorNearby, match=r"no prior within 25 m of lat .* m away"):
        prior.at(float(lat) + 0.02, float(lon), 0.0)


def test_route_through_a_simulated_world(world_run, tmp_path):
    w = world_run / "w"
    roads = read_osm_file(w / "osm" / "world.osm.pbf").records
    lonlat = max(roads, key=lambda r: float(np.ptp(r.lonlat_deg[:, 0]) + np.ptp(r.lonlat_deg[:, 1]))).lonlat_deg
    route = tmp_path / "route.geojson"
    route.write_text(json.dumps({"type": "LineString", "coordinates": lonlat.tolist()}))
    out, frames = tmp_path / "route.srp", tmp_path / "frames"
    r = smart("priors", "route", world_run / "run", route, "--out", out, "--sd", w / "osm" / "world.osm.pbf",
              "--imagery", w / "tiles", "--hdmap", w / "map" / "log_map_archive_SIM_world.json",
              "--cache", world_run / "cache", "--frames", frames)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "MB/km" in r.stderr and "50 km ≈" in r.stderr
    r = smart("predict", world_run / "run", "--data", frames, "--out", tmp_path / "pred.json", "--workers", "0")
    assert r.returncode == 0, r.stderr
    with SmartPrior.from_route(out) as prior:
        assert len(prior) >= 8 and prior.file.footer["route"]["city"] == "SIM"
        assert prior.file.footer["features"] == {"dtype": "int8", "stride": 1, "shape": [64, 50, 25]}
        _check_against_predict(prior, json.loads((tmp_path / "pred.json").read_text()), gt_from_dataset(frames))
        _check_lookups(prior)
    (tmp_path / "one.csv").write_text("lat,lon\n30.29,-97.7\n")
    r = smart("priors", "route", world_run / "run", tmp_path / "one.csv", "--out", tmp_path / "x.srp",
              "--sd", w / "osm" / "world.osm.pbf")  # fmt: skip
    assert r.returncode == 2 and "at least two" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.srp").exists()


def test_route_over_the_real_austin_sample(world_run, tmp_path, sim_cache):
    """Real OSM (the scenario's Overpass extract), imagery rendered from its HD map, the AV's drive as the route."""
    from smartdata.route.rows import RouteSourceSettings
    from smartmodel.cli.predict_cmd import predicted_frames
    from smartmodel.data.batch_stream import inference_loader
    from smartmodel.inference.route_priors import precompute_route_priors
    from smartmodel.inference.topology_calibration import read_threshold
    from smartmodel.train.checkpoint import load_run

    sc = AV2_SDPP / "55d42154-7f4e-431f-96db-153885f9adaa"
    t = pq.read_table(sc / f"scenario_{sc.name}.parquet", columns=["track_id", "position_x", "position_y"]).to_pydict()
    xy = np.array([(x, y) for i, x, y in zip(t["track_id"], t["position_x"], t["position_y"]) if i == "AV"])[::10]
    lat, lon = CityGeoref.for_city("ATX").city_to_wgs84(xy[:, 0], xy[:, 1])
    route = tmp_path / "drive.csv"
    route.write_text("latitude,longitude\n" + "".join(f"{a:.9f},{o:.9f}\n" for a, o in zip(lat, lon)))
    sources = RouteSourceSettings(
        sd=str(sc / f"scenario_{sc.name}_r_200.osm"), imagery="simulated",
        hd_maps=(str(sc / f"log_map_archive_{sc.name}.json"),), city="ATX", cache_root=str(sim_cache),
    )  # fmt: skip
    frames = tmp_path / "frames"
    summary = precompute_route_priors(
        world_run / "run", route, tmp_path / "austin.srp", sources, spacing_m=10.0, frames_out=frames
    )
    assert summary.poses >= 8 and summary.poses == summary.poses_sampled and summary.mb_per_km * 50 < 1000
    run = load_run(world_run / "run")
    loader, _ = inference_loader(frames, None, None, run.config, run.predict.batch_size, 0)
    threshold = run.predict.fixed_threshold or read_threshold(world_run / "run")
    pred = dict(predicted_frames(run, loader, None, "fp32", run.predict, threshold))
    with SmartPrior.from_route(tmp_path / "austin.srp") as prior:
        assert prior.file.footer["sources"]["sd"] == f"scenario_{sc.name}_r_200.osm"
        assert prior.file.footer["route"]["city"] == "ATX"
        _check_against_predict(prior, pred, gt_from_dataset(frames))
        _check_lookups(prior)
