"""experiments.mix_worlds: two datasets of one area key (city, sat_source) with different imagery offsets mix into one
training dataset in which every crop is corrected by its own dataset's offset, as when it is read alone."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq
import pytest

from experiments.mix_worlds import MixError, main, mix
from smartdata.registration.crop_correction import dataset_correction
from smartdata.registration.registration_file import AreaRegistration, DatasetRegistration, write_registration
from smartmodel.data.shard_index import RowGroupIndex
from tests.conftest import copy_scenarios, smart, write_pipeline


def _rows(ds):
    return [r for p in sorted((ds / "shards").glob("*.parquet")) for r in pq.read_table(p).to_pylist()]


@pytest.fixture(scope="module")
def worlds(tmp_path_factory, sim_cache):
    out = tmp_path_factory.mktemp("mix")
    for k, (name, offset) in enumerate((("wa", (1.2, -0.8)), ("wb", (-0.6, 0.4)))):
        root = copy_scenarios(out / name / "in", which=[k])
        pipe = write_pipeline(out / name / "p.toml", [root], sim_cache, inputs_per_task=4)
        r = smart("dataset", "build", pipe, "--out", out / name / "ds", "--workers", "1", "--no-preview")
        assert r.returncode == 0, r.stderr
        ds = out / name / "ds"
        rows = _rows(ds)
        ids = sorted(r["frame_id"] for r in rows)
        (ds / "splits.json").write_text(json.dumps({"train": ids[:-2], "val": ids[-2:], "test": []}))
        areas = sorted({(r["city"], r["sat_source"]) for r in rows})
        write_registration(ds, DatasetRegistration(tuple(AreaRegistration(c, s, offset) for c, s in areas), "train"))
    return out


def test_each_crop_keeps_its_own_worlds_offset(worlds):
    dst = mix(worlds, ["wa", "wb"], "both", val_every=1)
    mixed = dataset_correction(dst)
    for name in ("wa", "wb"):
        own = dataset_correction(worlds / name / "ds")
        alone = {r["frame_id"]: own.offset_for(r) for r in _rows(worlds / name / "ds")}
        got = {r["frame_id"]: mixed.offset_for(r) for r in _rows(dst) if r["frame_id"] in alone}
        assert got == alone and None not in got.values()  # every frame, its own world's offset
    splits = json.loads((dst / "splits.json").read_text())
    assert len(splits["train"]) + len(splits["val"]) == len(_rows(dst)) and len(splits["val"]) == 4
    assert RowGroupIndex.build(dst, "train").num_rows == len(splits["train"])  # the trainer's reader accepts it


def test_a_world_mixed_twice_is_refused_naming_it(worlds, tmp_path, capsys):
    shutil.copytree(worlds / "wa", worlds / "wa_copy")
    with pytest.raises(MixError, match="wa_copy"):
        mix(worlds, ["wa", "wa_copy"], "twice", val_every=1)
    assert main(["wa", "nowhere", "--name", "x", "--out", str(worlds)]) == 2
    assert "nowhere" in capsys.readouterr().err
