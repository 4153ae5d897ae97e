"""Geo-disjoint splits, and the dataset inspection commands (info, show, gt)."""

import json

import cv2
import pytest

from smartdata.dataset.splits import FrameFootprint, footprints_from_path, geo_disjoint_split
from tests.conftest import copy_scenarios, smart, write_pipeline


@pytest.fixture(scope="module")
def sample_ds(tmp_path_factory, sim_cache):
    d = tmp_path_factory.mktemp("split")
    root = copy_scenarios(d / "in")
    pipe = write_pipeline(d / "p.toml", [root], sim_cache, inputs_per_task=4)
    r = smart("dataset", "build", pipe, "--out", d / "ds", "--workers", "2")
    assert r.returncode == 0, r.stderr
    return d / "ds"


def test_split_of_the_sample_has_no_overlapping_footprints(sample_ds, tmp_path):
    r = smart(
        "dataset", "split", sample_ds, "--geo-disjoint", "--cell-m", "200", "--val", "0.3", "--out", tmp_path / "s.json"
    )
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["overlapping_train_eval_pairs"] == 0
    splits = json.loads((tmp_path / "s.json").read_text())
    assert set(splits) == {"train", "val", "test"} and splits["val"] and splits["train"]
    fps = {f.frame_id: f for f in footprints_from_path(sample_ds)}
    for v in splits["val"]:
        for t in splits["train"]:
            assert not fps[v].polygon().intersects(fps[t].polygon())
    assert report["min_train_val_footprint_distance_m"] > 0
    assert len(splits["train"]) + len(splits["val"]) + report["dropped_straddling"]["val"] == len(fps)
    assert not (sample_ds / "splits.json").exists()  # only --out is written
    r = smart("dataset", "split", sample_ds, "--geo-disjoint", "--cell-m", "200", "--val", "0.3")
    assert r.returncode == 0, r.stderr
    assert json.loads((sample_ds / "splits.json").read_text()) == splits  # the default, where later commands look
    (sample_ds / "splits.json").unlink()


def test_split_warns_when_a_split_comes_out_empty(tmp_path):
    one = copy_scenarios(tmp_path / "in", which=[5])  # one Miami scenario: all its frames in one 1000 km cell
    frames = smart("av2", "frames", one, "--json", "--rate-hz", "1").stdout
    (tmp_path / "f.json").write_text(frames)
    r = smart(
        "dataset",
        "split",
        tmp_path / "f.json",
        "--geo-disjoint",
        "--cell-m",
        "1000000",
        "--val",
        "0.3",
        "--out",
        tmp_path / "s.json",
    )
    assert r.returncode == 0, r.stderr
    assert "split 'val' is empty" in r.stderr and "--cell-m" in r.stderr


def test_buffer_and_consistency_across_datasets(sample_ds, tmp_path):
    """A frames list (OpenLane-V2-style) split together with the shards gets consistent cells."""
    frames = smart("av2", "frames", next(sample_ds.parent.glob("in")), "--json", "--rate-hz", "0.5").stdout
    fl = tmp_path / "ol2_frames.json"
    renamed = [dict(f, frame_id="ol2_" + f["frame_id"]) for f in json.loads(frames)]
    fl.write_text(json.dumps(renamed))
    r = smart(
        "dataset",
        "split",
        sample_ds,
        fl,
        "--geo-disjoint",
        "--val",
        "0.3",
        "--buffer-m",
        "10",
        "--out",
        tmp_path / "s.json",
    )
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    splits = json.loads((tmp_path / "s.json").read_text())
    assert rep["overlapping_train_eval_pairs"] == 0
    if rep["min_train_val_footprint_distance_m"] is not None:
        assert rep["min_train_val_footprint_distance_m"] >= 10 - 1e-6
    # the same place never lands in train in one dataset and in val in the other
    train, val = set(splits["train"]), set(splits["val"])
    pairs = [(f["frame_id"], f["frame_id"][4:]) for f in renamed]
    for a, b in pairs:
        assert not (a in train and b in val) and not (a in val and b in train)
    assert any(a in val and b in val for a, b in pairs)  # twins do share val


def test_split_is_seeded_and_validates(tmp_path):
    frames = [FrameFootprint(f"f{i}", "ATX", 300.0 * i, 0.0, 0.0) for i in range(20)]
    a = geo_disjoint_split(frames, 200, 0.2, 0.1, seed=1)
    b = geo_disjoint_split(list(reversed(frames)), 200, 0.2, 0.1, seed=1)
    assert a.splits == b.splits and a.splits["test"] and a.overlapping_pairs == 0
    assert geo_disjoint_split(frames, 200, 0.2, 0.1, seed=2).splits != a.splits
    r = smart("dataset", "split", tmp_path, "--out", tmp_path / "x.json")
    assert r.returncode == 2 and "--geo-disjoint" in r.stderr


def test_info_show_gt(sample_ds, tmp_path):
    r = smart("dataset", "info", sample_ds, "--json")
    info = json.loads(r.stdout)
    assert info["counts"]["frames"] == 88 and set(info["cities"]) == {"ATX", "MIA", "PAO", "PIT"}
    from smartdata.shards.reader import DatasetReader

    fid = DatasetReader(sample_ds).frame_ids()[3]
    r = smart("dataset", "show", sample_ds, fid, "--out", tmp_path / "f.png")
    assert r.returncode == 0, r.stderr
    assert cv2.imread(str(tmp_path / "f.png")).shape == (1000, 500, 3)
    r = smart("dataset", "show", sample_ds, "no_such_frame", "--out", tmp_path / "g.png")
    assert r.returncode == 2 and "no_such_frame" in r.stderr
    r = smart("dataset", "gt", sample_ds, "--out", tmp_path / "gt.json")
    gt = json.loads((tmp_path / "gt.json").read_text())
    assert len(gt) == 88 and all(len(l["points"]) == 11 for f in gt.values() for l in f["lane_centerline"])
    # the ground truth evaluates perfectly against itself (confidences added)
    pred = {
        k: {
            "lane_centerline": [dict(l, confidence=1.0 - 0.001 * i) for i, l in enumerate(v["lane_centerline"])],
            "topology_lclc": v["topology_lclc"],
        }
        for k, v in gt.items()
    }
    (tmp_path / "pred.json").write_text(json.dumps(pred))
    r = smart("eval", "--gt", sample_ds, "--pred", tmp_path / "pred.json", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["DET_l"] == pytest.approx(1.0)


def test_info_of_a_view_whose_manifest_lists_shards_only(sample_ds, tmp_path):
    """A folder of symlinked shards with a hand-made manifest (a union of datasets) is described, not a KeyError."""
    view = tmp_path / "view"
    (view / "shards").mkdir(parents=True)
    manifest = json.loads((sample_ds / "manifest.json").read_text())
    for s in manifest["shards"]:
        (view / s["path"]).symlink_to(sample_ds / s["path"])
    (view / "manifest.json").write_text(json.dumps({"shards": manifest["shards"], "counts": {"frames": 88}}))
    r = smart("dataset", "info", view)
    assert r.returncode == 0, r.stderr
    assert "frames skipped" in r.stdout and "—" in r.stdout and "frames in ATX" in r.stdout
