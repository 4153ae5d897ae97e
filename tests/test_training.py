"""Training on real shards: a tiny model overfits a handful of frames; the train/predict/priors CLI."""

import json

import numpy as np
import pytest
import torch

from smartmodel.config import get_config
from smartmodel.data import ShardDataset, load_samples
from smartmodel.training import TrainConfig, evaluate_samples, load_model, train

from .dataset_fixtures import copy_scenarios, smart, write_pipeline

OVERFIT = dict(d_model=64, bev_h=50, bev_w=25, num_queries=32, image_h=100, image_w=50, w_pts=10.0)


@pytest.fixture(scope="module")
def small_ds(tmp_path_factory, sim_cache):
    d = tmp_path_factory.mktemp("train")
    root = copy_scenarios(d / "in", which=[0, 2, 5])
    pipe = write_pipeline(d / "p.toml", [root], sim_cache, inputs_per_task=3)
    r = smart("dataset", "build", pipe, "--out", d / "ds", "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    r = smart("dataset", "split", d / "ds", "--geo-disjoint", "--cell-m", "500", "--val", "0.3", "--out", d / "ds" / "splits.json")
    assert r.returncode == 0, r.stderr
    return d / "ds"


def test_dataset_streams_and_shards_by_rank(small_ds):
    mc = get_config("smart_tiny")
    a = {s["frame_id"] for s in ShardDataset(small_ds, None, (mc.image_h, mc.image_w), 64, rank=0, world_size=2)}
    b = {s["frame_id"] for s in ShardDataset(small_ds, None, (mc.image_h, mc.image_w), 64, rank=1, world_size=2)}
    assert a and b and not a & b and len(a | b) == 33
    s = next(iter(ShardDataset(small_ds, "train", (mc.image_h, mc.image_w), 64)))
    assert s["image"].shape == (3, mc.image_h, mc.image_w) and s["sd_points"].shape == (64, 11, 2)
    assert s["target"]["points"].ndim == 3 and s["target"]["points"].shape[1:] == (11, 3)
    assert float(s["target"]["points"].min()) >= 0 and float(s["target"]["points"].max()) <= 1
    splits = json.loads((small_ds / "splits.json").read_text())
    assert {x["frame_id"] for x in ShardDataset(small_ds, "train", (100, 50), 64)} == set(splits["train"])


def test_tiny_model_overfits_a_handful_of_frames(small_ds, tmp_path):
    torch.set_num_threads(2)
    mc = get_config("smart_tiny", **OVERFIT)
    ids = sorted(json.loads((small_ds / "splits.json").read_text())["train"])
    samples = load_samples(small_ds, None, (mc.image_h, mc.image_w), mc.sd_max_polylines, frame_ids={ids[0], ids[len(ids) // 2]})
    cfg = TrainConfig(model="smart_tiny", overrides=OVERFIT, max_steps=1000, split=None, val_split=None, batch_size=2, lr=2e-3,
                      warmup_steps=20, log_every=100, ckpt_every=10_000)
    train(cfg, small_ds, tmp_path / "run", samples=samples, progress=False)
    model, _, post = load_model(tmp_path / "run")
    res = evaluate_samples(model, samples, post)
    assert res["DET_l"] >= 0.9, res
    rows = [json.loads(l) for l in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["loss"] < 0.2 * rows[0]["loss"]


def test_train_predict_eval_priors_cli(small_ds, tmp_path):
    pipe = tmp_path / "t.toml"
    pipe.write_text('[model]\nconfig = "smart_tiny"\n[model.overrides]\nimage_h = 100\nimage_w = 50\n[train]\nbatch_size = 2\nmax_steps = 6\nwarmup_steps = 2\nlog_every = 1\nckpt_every = 3\nval_every = 3\n')
    r = smart("train", pipe, "--data", small_ds, "--out", tmp_path / "run")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(l) for l in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [x["step"] for x in rows if "loss" in x] == [1, 2, 3, 4, 5, 6] and any("val" in x for x in rows)
    assert (tmp_path / "run" / "last.pt").is_file()
    r = smart("calibrate", tmp_path / "run", "--data", small_ds, "--split", "train", "--frames", "6")
    assert r.returncode == 0, r.stderr
    cal = json.loads((tmp_path / "run" / "topology_calibration.json").read_text())
    assert cal["split"] == "train" and cal["n_frames"] == 6 and 0 < cal["threshold"] < 1
    r = smart("predict", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", tmp_path / "pred.json")
    assert r.returncode == 0, r.stderr
    assert f"topology threshold {cal['threshold']:g}" in r.stderr
    r = smart("eval", "--gt", small_ds, "--split", "val", "--pred", tmp_path / "pred.json", "--json")
    assert r.returncode == 0, r.stderr
    assert 0 <= json.loads(r.stdout)["DET_l"] <= 1
    fid = sorted(json.loads((tmp_path / "pred.json").read_text()))[0]
    r = smart("show-pred", tmp_path / "pred.json", "--data", small_ds, "--frame-id", fid, "--out", tmp_path / "p.png")
    assert r.returncode == 0 and (tmp_path / "p.png").is_file()
    r = smart("priors", "export", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", tmp_path / "priors")
    assert r.returncode == 0, r.stderr
    index = json.loads((tmp_path / "priors" / "index.json").read_text())
    assert index["dtype"] == "float16" and fid in index["frames"]
    from smartmodel.priors import SmartPrior

    feats = SmartPrior.from_export(tmp_path / "priors", [fid])
    assert feats.shape == (1, 64, 50, 25)
    prior = SmartPrior(tmp_path / "run")
    mc = prior.config
    sample = next(iter(ShardDataset(small_ds, "val", (mc.image_h, mc.image_w), mc.sd_max_polylines, frame_ids={fid})))
    from smartmodel.data import collate

    batch = collate([sample])
    q = prior.bev_queries(batch)
    tokens, pos = prior.memory(batch)
    assert q.shape == (1, 50 * 25, 64) and tokens.shape == pos.shape == (1, 1250, 64)
    np.testing.assert_allclose(q[0].T.reshape(64, 50, 25).numpy(), feats[0].numpy(), atol=2e-2, rtol=1e-2)  # float16 export
    r = smart("train", pipe, "--data", small_ds, "--out", tmp_path / "run", "--max-steps", "8", "--resume")
    assert r.returncode == 0, r.stderr
