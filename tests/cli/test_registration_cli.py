"""Imagery registration as a data step, end to end on a small simulated world (its imagery drawn a known offset off
the HD map): a build with ``[imagery] register = "auto"`` cuts crops whose markings line up with the GT lanes;
``smart dataset register`` records the offset, ``info`` shows it, ``show`` and ``smart sat register`` draw it; a
city whose frames do not determine the offset gets the reason, not a guess."""

from __future__ import annotations

import json
import math

import pytest

from smartdata.registration.dataset_register import area_rows
from smartdata.registration.estimator import estimate_areas
from smartdata.sim.world import WorldParams, make_world
from tests.conftest import smart


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    d = tmp_path_factory.mktemp("regworld")
    make_world(WorldParams(seed=11, size_m=600, scenarios=10), d / "world")
    truth = json.loads((d / "world" / "world.json").read_text())["imagery"]["georegistration_offset_m"]
    return d, tuple(truth)


def _pipeline(d, name: str, imagery_extra: str) -> str:
    path = d / f"{name}.toml"
    path.write_text(
        f"""[dataset]
name = "{name}"
cache_root = "world/cache"
[inputs]
roots = ["world/scenarios"]
[sampling]
rate_hz = 0.5
[sd]
source = "world/osm/world.osm.pbf"
[imagery]
source = "world/tiles"
{imagery_extra}
"""
    )
    return str(path)


def test_register_auto_cuts_crops_that_line_up_with_the_lanes(world):
    d, truth = world
    r = smart("dataset", "build", _pipeline(d, "auto", 'register = "auto"'), "--out", d / "auto", "--workers", 1)
    assert r.returncode == 0, r.stderr
    assert "crops are cut registered" in r.stderr
    reg = json.loads((d / "auto" / "registration.json").read_text())
    (area,) = reg["areas"]
    assert area["method"] == "auto" and area["offset_m"] == area["applied_m"]
    assert math.dist(area["offset_m"], truth) < 0.25
    rows = list(area_rows(d / "auto", None))
    assert {(r["sat_offset_east_m"], r["sat_offset_north_m"]) for r in rows} == {tuple(area["applied_m"])}
    stored = [{k: v for k, v in r.items() if not k.startswith("sat_offset")} for r in rows]  # the crops as they are
    (residual,) = estimate_areas(stored)
    assert residual.determined and math.hypot(residual.east_m, residual.north_m) < 0.2  # the peak sits at zero
    again = smart("dataset", "register", d / "auto", "--json")  # estimated on registered crops: the total offset
    (est,) = json.loads(again.stdout)["areas"]
    assert est["method"] == "estimated" and math.dist(est["offset_m"], area["offset_m"]) < 0.1


def test_dataset_register_info_show_and_sat_register(world):
    d, truth = world
    r = smart("dataset", "build", _pipeline(d, "plain", ""), "--out", d / "plain", "--workers", 1, "--no-preview")
    assert r.returncode == 0, r.stderr
    assert not (d / "plain" / "registration.json").exists()
    few = smart("dataset", "register", d / "plain", "--frames", 8)
    assert few.returncode == 0, few.stderr
    assert "no offset, crops are read as stored" in few.stdout and "fewer than the 20" in few.stdout
    r = smart("dataset", "register", d / "plain", "--json")
    assert r.returncode == 0, r.stderr
    (area,) = json.loads(r.stdout)["areas"]
    assert area["n_frames"] >= 20 and area["applied_m"] == [0.0, 0.0] and math.dist(area["offset_m"], truth) < 0.25
    info = smart("dataset", "info", d / "plain", "--json")
    assert json.loads(info.stdout)["registration"]["areas"][0]["offset_m"] == area["offset_m"]
    assert "imagery registration" in smart("dataset", "info", d / "plain").stdout
    fid = next(iter(area_rows(d / "plain", None, 1)))["frame_id"]
    assert smart("dataset", "show", d / "plain", fid, "--out", d / "show.png").returncode == 0
    assert (d / "show.png").stat().st_size > 0
    sat = smart("sat", "register", d / "plain", "--frames", 60, "--out", d / "check.png")
    assert sat.returncode == 0, sat.stderr
    assert "m north of the HD map" in sat.stdout and (d / "check.png").stat().st_size > 0
    bad = smart("sat", "register", "--source", "world/tiles")
    assert bad.returncode == 2 and "--hdmap" in bad.stderr


def test_offsets_known_by_hand_are_applied_at_build(world):
    d, truth = world
    extra = f"offsets_m = {{SIM = [{truth[0]}, {truth[1]}]}}"
    r = smart("dataset", "build", _pipeline(d, "given", extra), "--out", d / "given", "--workers", 1, "--no-preview")
    assert r.returncode == 0, r.stderr
    (area,) = json.loads((d / "given" / "registration.json").read_text())["areas"]
    assert area["method"] == "given" and area["offset_m"] == list(truth) == area["applied_m"]
    rows = [{k: v for k, v in r.items() if not k.startswith("sat_offset")} for r in area_rows(d / "given", None)]
    (residual,) = estimate_areas(rows)
    assert math.hypot(residual.east_m, residual.north_m) < 0.2
