"""OSM degradation profiles of simulated worlds: the real_sample profile's service ways hang off street ways at a
shared node and follow no HD lane, its lane-tag rates are the real sample's, rewriting a world's OSM gives what
make_world writes, and the default profile leaves a world as it was."""

import hashlib
import json
import shutil

import numpy as np
import osmium
import pytest

from smartdata.errors import ConfigError, InputFileError
from smartdata.geo.georef import CityGeoref
from smartdata.sim.osm_degradation import PROFILES, insert_vertices, profile, service_spurs
from smartdata.sim.road_network import generate_network
from smartdata.sim.world import WorldParams, make_world, rewrite_osm, write_osm
from tests.conftest import smart


def _ways(pbf):
    nodes, ways = {}, []

    class Handler(osmium.SimpleHandler):
        def node(self, n):
            nodes[n.id] = (n.location.lon, n.location.lat)

        def way(self, w):
            ways.append(([n.ref for n in w.nodes], dict(w.tags)))

    Handler().apply_file(str(pbf))
    return nodes, ways


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def light_world(tmp_path_factory):
    d = tmp_path_factory.mktemp("osmdeg") / "light"
    make_world(WorldParams(seed=5, size_m=400, scenarios=2), d)
    return d


def test_rewrite_gives_what_make_world_writes_and_keeps_the_rest(light_world, tmp_path):
    direct = tmp_path / "direct"
    make_world(WorldParams(seed=5, size_m=400, scenarios=2, osm_profile="real_sample"), direct)
    copy = tmp_path / "copy"
    shutil.copytree(light_world, copy)
    world = rewrite_osm(copy, "real_sample")
    assert world["parameters"]["osm_profile"] == "real_sample"
    assert json.loads((copy / "world.json").read_text())["parameters"]["osm_profile"] == "real_sample"
    assert _digest(copy / "osm" / "world.osm.pbf") == _digest(direct / "osm" / "world.osm.pbf")
    assert _digest(copy / "osm" / "world.osm.pbf") != _digest(light_world / "osm" / "world.osm.pbf")
    hd = "map/log_map_archive_SIM_world.json"
    assert _digest(copy / hd) == _digest(direct / hd) == _digest(light_world / hd)
    for t in sorted((light_world / "tiles").rglob("*.jpg"))[:5]:
        assert _digest(t) == _digest(direct / t.relative_to(light_world))


def test_service_ways_hang_off_streets_and_follow_no_hd_lane(light_world, tmp_path):
    copy = tmp_path / "w"
    shutil.copytree(light_world, copy)
    rewrite_osm(copy, "real_sample")
    nodes, ways = _ways(copy / "osm" / "world.osm.pbf")
    streets = [ids for ids, tags in ways if tags["highway"] != "service"]
    service = [(ids, tags) for ids, tags in ways if tags["highway"] == "service"]
    assert len(service) >= 5
    interior = {n for ids in streets for n in ids[1:-1]}
    georef = CityGeoref.for_city("SIM")
    hd = json.loads((copy / "map" / "log_map_archive_SIM_world.json").read_text())
    lane_xy = np.array([[p["x"], p["y"]] for seg in hd["lane_segments"].values() for p in seg["centerline"]])
    far = 0
    for ids, tags in service:
        assert ids[0] in interior, "a service way starts at an interior node of a street way (a shared node)"
        assert "lanes" not in tags and tags["service"] in ("driveway", "parking_aisle")
        assert len(ids) == (3 if tags["service"] == "parking_aisle" else 2)
        lon, lat = np.array([nodes[n] for n in ids[1:]]).T
        x, y = georef.wgs84_to_city(lat, lon)
        d = np.sqrt(((np.stack([x, y], 1)[:, None] - lane_xy[None]) ** 2).sum(-1)).min(1)
        far += bool(d.max() > 6.0)
    assert far / len(service) > 0.8, "service ways lead away from the mapped lanes"


def test_real_sample_lane_tag_rates_and_service_density(light_world, tmp_path):
    rewrite_osm(shutil.copytree(light_world, tmp_path / "w"), "real_sample")  # registers the world's SIM frame
    net = generate_network(11, 1600.0)
    pbf = tmp_path / "big.osm.pbf"
    write_osm(net, CityGeoref.for_city("SIM"), np.random.default_rng(0), pbf, profile("real_sample"))
    _, ways = _ways(pbf)
    by_class: dict[str, list[bool]] = {}
    for _, tags in ways:
        by_class.setdefault(tags["highway"], []).append("lanes" in tags)
    deg = PROFILES["real_sample"]
    for hw in ("residential", "secondary"):
        n = len(by_class[hw])
        assert abs(np.mean(by_class[hw]) - deg.lanes_known[hw]) < 3 * np.sqrt(0.25 / n) + 0.02, hw
    assert not any(by_class["service"])
    street_km = sum(np.linalg.norm(np.diff(s.polyline, axis=0), axis=1).sum() for s in net.streets) / 1000
    assert 0.7 * deg.service_per_km < len(by_class["service"]) / street_km < 1.3 * deg.service_per_km


def test_spurs_start_on_the_street_clear_of_its_ends():
    line = np.array([[0.0, 0.0], [50.0, 0.0], [100.0, 10.0]])
    rng = np.random.default_rng(1)
    spurs = service_spurs(line, PROFILES["real_sample"], rng)
    assert spurs
    new_line, at = insert_vertices(line, spurs)
    assert len(new_line) == len(line) + len(spurs)
    for (_, spur), k in zip(spurs, at):
        assert np.allclose(new_line[k], spur[0])
        assert 20.0 <= np.linalg.norm(spur[-1] - spur[0]) <= 60.0 + 1e-6
        assert np.linalg.norm(spur[0] - line[0]) >= 20.0 - 1e-6 and np.linalg.norm(spur[0] - line[-1]) >= 19.0
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(new_line, axis=0), axis=1))])
    assert np.isclose(arc[-1], 50.0 + np.hypot(50.0, 10.0)), "inserted vertices lie on the polyline, in order"
    assert service_spurs(line[:2] * 0.3, PROFILES["real_sample"], rng) == [], "too short for any spur"
    assert service_spurs(line, PROFILES["light"], rng) == []


def test_bad_profile_and_bad_world_say_what_to_change(tmp_path):
    with pytest.raises(ConfigError, match="real_sample"):
        profile("heavy")
    with pytest.raises(ConfigError, match="remake the world"):
        rewrite_osm(tmp_path, "light")
    with pytest.raises(InputFileError, match="not a simulated world"):
        rewrite_osm(tmp_path, "real_sample")
    r = smart("sim", "osm", tmp_path, "--osm-profile", "real_sample")
    assert r.returncode != 0 and "not a simulated world" in r.stderr and str(tmp_path) in r.stderr
    r = smart("sim", "city", "--out", tmp_path / "x", "--osm-profile", "heavy")
    assert r.returncode != 0 and "unknown OSM degradation profile" in r.stderr
    assert not (tmp_path / "x").exists()


def test_a_rewrite_that_fails_midway_keeps_the_old_osm(light_world, tmp_path, monkeypatch):
    import smartdata.sim.world as world_module

    copy = tmp_path / "w"
    shutil.copytree(light_world, copy)
    before = _digest(copy / "osm" / "world.osm.pbf")
    real_writer = world_module.osmium.SimpleWriter

    class FailingWriter:
        def __init__(self, *args, **kw):
            self._inner = real_writer(*args, **kw)
            self.add_node = self._inner.add_node

        def add_way(self, way):
            raise KeyboardInterrupt

    monkeypatch.setattr(world_module.osmium, "SimpleWriter", FailingWriter)
    with pytest.raises(KeyboardInterrupt):
        rewrite_osm(copy, "real_sample")
    assert _digest(copy / "osm" / "world.osm.pbf") == before
    assert not list((copy / "osm").glob(".tmp-*"))
