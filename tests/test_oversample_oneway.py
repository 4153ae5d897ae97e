"""experiments.oversample_oneway: the training frames with a one-way lane appear ``repeat`` times in the training
split, as copies the trainer's reader accepts, with the world's validation split and imagery correction unchanged."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from experiments.oversample_oneway import has_one_way_lane, main, oversample
from smartdata.registration.crop_correction import dataset_correction
from smartdata.registration.registration_file import AreaRegistration, DatasetRegistration, write_registration
from smartmodel.data.shard_index import RowGroupIndex
from tests.conftest import copy_scenarios, smart, write_pipeline


def _rows(ds):
    return [r for p in sorted((ds / "shards").glob("*.parquet")) for r in pq.read_table(p).to_pylist()]


def test_a_lane_without_an_opposite_lane_is_one_way():
    forward = [[float(x), 0.0, 0.0] for x in range(0, 33, 3)]
    backward = [[float(x), 3.5, 0.0] for x in range(30, -3, -3)]
    assert not has_one_way_lane([forward, backward])
    assert has_one_way_lane([forward])


@pytest.fixture(scope="module")
def world(tmp_path_factory, sim_cache):
    out = tmp_path_factory.mktemp("oneway")
    root = copy_scenarios(out / "w" / "in", which=[0, 1])
    pipe = write_pipeline(out / "w" / "p.toml", [root], sim_cache, inputs_per_task=4)
    r = smart("dataset", "build", pipe, "--out", out / "w" / "ds", "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    ds = out / "w" / "ds"
    rows = _rows(ds)
    ids = sorted(r["frame_id"] for r in rows)
    (ds / "splits.json").write_text(json.dumps({"train": ids[:-2], "val": ids[-2:], "test": []}))
    areas = sorted({(r["city"], r["sat_source"]) for r in rows})
    write_registration(ds, DatasetRegistration(tuple(AreaRegistration(c, s, (0.7, -0.3)) for c, s in areas), "train"))
    return out


def test_frames_with_a_one_way_lane_are_repeated(world):
    src = world / "w" / "ds"
    splits = json.loads((src / "splits.json").read_text())
    train = set(splits["train"])
    with_one_way = {r["frame_id"] for r in _rows(src) if r["frame_id"] in train and has_one_way_lane(r["lane_points"])}
    assert with_one_way, "the fixture needs a training frame with a one-way lane"
    dst = oversample(world, "w", "w_ow3", repeat=3)
    new = json.loads((dst / "splits.json").read_text())
    assert new["val"] == splits["val"]
    copies = [fid for fid in new["train"] if "~r" in fid]
    assert sorted(c.split("~r")[0] for c in copies) == sorted(list(with_one_way) * 2)
    assert len(new["train"]) == len(splits["train"]) + len(copies) == len(set(new["train"]))
    assert RowGroupIndex.build(dst, "train").num_rows == len(new["train"])  # the trainer's reader accepts it
    rows = {r["frame_id"]: r for r in _rows(dst)}
    own = dataset_correction(src)
    for fid in copies:  # a copy is its original, corrected as it
        original = rows[fid.split("~r")[0]]
        assert rows[fid]["sat_jpeg"] == original["sat_jpeg"]
        assert dataset_correction(dst).offset_for(rows[fid]) == own.offset_for(original)


def test_an_unregistered_world_is_refused_naming_it(world, capsys):
    assert main(["nowhere", "--name", "x", "--out", str(world)]) == 2
    assert "nowhere" in capsys.readouterr().err
