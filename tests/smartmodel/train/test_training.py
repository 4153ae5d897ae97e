"""Training from streamed shards: the loader's determinism and sharding, overfitting a handful of real frames,
exact resume (workers, gloo ranks under torchrun), devices and precisions, run folders, the train/predict/priors CLI,
and memory bounded by the loader, not by the dataset's size."""

import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from smartmodel.config import get_config
from smartmodel.data.batch_plans import SequentialPlan, ShuffledPlan
from smartmodel.data.batch_stream import BatchStream, EncodeSettings, inference_loader, make_loader
from smartmodel.data.shard_index import RowGroupIndex
from smartmodel.errors import DataError
from smartmodel.train.checkpoint import load_model
from smartmodel.train.engine import evaluate
from smartmodel.train.run import TrainConfig, train
from tests.conftest import copy_scenarios, smart, write_pipeline

PAPER_STEPS = 14  # smart_paper at a reduced grid and 50 queries, batch 2, one CPU thread: under a second a step
OVERFIT = dict(
    d_model=64,
    bev_h=50,
    bev_w=25,
    num_queries=32,
    image_h=100,
    image_w=50,
    w_pts=10.0,
    dense_aux=False,
    sat_proposals=0,
)  # the training machinery (the recipe overfits in test_smart_paper_with_its_recipe_…)
MICRO = dict(
    d_model=32,
    n_heads=4,
    bev_h=20,
    bev_w=10,
    num_queries=12,
    image_h=64,
    image_w=32,
    ffn_dim=64,
    backbone_width=8,
    num_proposals=8,
)
# a run of the MICRO model over every frame, logging each step, no validation, no checkpoints but the last
MICRO_RUN = dict(
    model="smart_tiny", overrides=MICRO, batch_size=2, log_every=1, ckpt_every=100, split=None, val_split=None
)
TINY_TOML = """[model]
config = "smart_tiny"
[model.overrides]
image_h = 100
image_w = 50
[train]
batch_size = 2
max_steps = 6
warmup_steps = 2
log_every = 1
ckpt_every = 3
val_every = 3
"""


@pytest.fixture(scope="module")
def small_ds(tmp_path_factory, sim_cache):
    d = tmp_path_factory.mktemp("train")
    root = copy_scenarios(d / "in", which=[0, 2, 5])
    pipe = write_pipeline(d / "p.toml", [root], sim_cache, inputs_per_task=3)
    r = smart("dataset", "build", pipe, "--out", d / "ds", "--workers", "1", "--no-preview")
    assert r.returncode == 0, r.stderr
    r = smart(
        "dataset",
        "split",
        d / "ds",
        "--geo-disjoint",
        "--cell-m",
        "500",
        "--val",
        "0.3",
        "--out",
        d / "ds" / "splits.json",
    )
    assert r.returncode == 0, r.stderr
    return d / "ds"


def _losses(run: Path) -> list[tuple[int, float]]:
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    return [(r["step"], r["loss"]) for r in rows if "loss" in r]


def _stream(ds, plan_kind="shuffled", world=1, rank=0, batch=3, steps=range(12), seed=5):
    mc = get_config("smart_tiny")
    index = RowGroupIndex.build(ds, None)
    plan = (
        ShuffledPlan(index, batch, seed, rank, world, mix_groups=2)
        if plan_kind == "shuffled"
        else SequentialPlan(index, batch)
    )
    return BatchStream(
        index,
        plan,
        steps,
        EncodeSettings((mc.image_h, mc.image_w), mc.sd_max_polylines),
        rot180_prob=0.5,
        seed=seed,
        rank=rank,
    )


def test_batches_are_a_function_of_the_step_whatever_the_workers(small_ds):
    stream = _stream(small_ds)
    seq0 = [(b["step"], b["frame_ids"], b["image"].sum().item()) for b in make_loader(stream, 0)]
    seq2 = [(b["step"], b["frame_ids"], b["image"].sum().item()) for b in make_loader(stream, 2)]
    assert seq0 == seq2 and [s for s, _, _ in seq0] == list(range(12))
    later = [(b["step"], b["frame_ids"]) for b in make_loader(_stream(small_ds, steps=range(7, 12)), 2)]
    assert later == [(s, f) for s, f, _ in seq0[7:]]  # a resumed run replays the same batches
    other_seed = [b["frame_ids"] for b in make_loader(_stream(small_ds, seed=6), 0)]
    assert other_seed != [f for _, f, _ in seq0]
    n = RowGroupIndex.build(small_ds, None).num_rows
    epoch = [f for _, f, _ in seq0[: n // 3]]
    flat = [x for f in epoch for x in f]
    assert len(flat) == len(set(flat)) == 3 * (n // 3)  # an epoch sees a frame at most once


def test_ranks_get_disjoint_balanced_slices_with_equal_step_counts(small_ds):
    index = RowGroupIndex.build(small_ds, None)
    plans = [ShuffledPlan(index, 2, 0, r, 2, mix_groups=2) for r in range(2)]
    e0 = [p._layout(0) for p in plans]
    assert e0[0].steps == e0[1].steps
    ids = [{(int(g), int(r)) for g, r in zip(lay.groups, lay.rows)} for lay in e0]
    assert not ids[0] & ids[1] and len(ids[0] | ids[1]) == index.num_rows
    assert {g for g, _ in ids[0]}.isdisjoint({g for g, _ in ids[1]})  # whole row groups per rank
    steps = [p.epoch_of(40) for p in plans]
    assert steps[0] == steps[1]


def test_sequential_plan_keeps_file_order_and_split(small_ds):
    splits = json.loads((small_ds / "splits.json").read_text())
    mc = get_config("smart_tiny")
    loader, n = inference_loader(small_ds, "val", None, mc, batch_size=4, workers=2)
    ids = [f for b in loader for f in b["frame_ids"]]
    assert set(ids) == set(splits["val"]) and len(ids) == n
    assert ids == RowGroupIndex.build(small_ds, "val").frame_ids()


def test_tiny_model_overfits_a_handful_of_frames(small_ds, tmp_path):
    torch.set_num_threads(1)  # the suite runs two tests at a time on 2 cores (pytest -n 2)
    ids = sorted(json.loads((small_ds / "splits.json").read_text())["train"])
    keep = {ids[0], ids[len(ids) // 2]}
    cfg = TrainConfig(
        model="smart_tiny",
        overrides=OVERFIT,
        max_steps=500,  # DET_l 1.00 at 500 steps (34 s alone on one thread); 0.88 at 400 steps and lr 3e-3
        split=None,
        val_split=None,
        batch_size=2,
        lr=2e-3,
        warmup_steps=20,
        log_every=100,
        ckpt_every=10_000,
        num_workers=0,
        cache_samples=2,
        device="cpu",
    )
    train(cfg, small_ds, tmp_path / "run", frame_ids=keep, progress=False)
    model, mc, post = load_model(tmp_path / "run")
    loader, _ = inference_loader(small_ds, None, None, mc, 2, 0, frame_ids=keep)
    res = evaluate(model, loader, torch.device("cpu"))
    assert res["DET_l"] >= 0.9, res
    losses = _losses(tmp_path / "run")
    assert losses[-1][1] < 0.2 * losses[0][1]


def test_resume_mid_epoch_with_two_workers_matches_the_uninterrupted_run(small_ds, tmp_path):
    cfg = TrainConfig(**MICRO_RUN, max_steps=10, warmup_steps=2, num_workers=2, rot180_prob=0.5, shuffle_groups=2)
    full = train(cfg, small_ds, tmp_path / "a", progress=False)
    train(replace(cfg, stop_at=7), small_ds, tmp_path / "b", progress=False)
    resumed = train(cfg, small_ds, tmp_path / "b", resume=True, progress=False)
    la, lb = _losses(tmp_path / "a"), _losses(tmp_path / "b")
    assert [s for s, _ in lb] == list(range(1, 11))
    for (sa, a), (sb, b) in zip(la, lb):
        assert sa == sb and a == pytest.approx(b, rel=1e-5, abs=1e-6), (sa, a, b)
    assert full["loss"] == pytest.approx(resumed["loss"], rel=1e-5)


def _torchrun(*args, **kw):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc-per-node",
            "2",
            "-m",
            "smartmodel.cli",
            *map(str, args),
        ],
        capture_output=True,
        text=True,
        env=env,
        **kw,
    )


def test_two_gloo_ranks_under_torchrun_resume_exactly(small_ds, tmp_path):
    toml = tmp_path / "ddp.toml"
    toml.write_text(
        '[model]\nconfig = "smart_tiny"\n[model.overrides]\n'
        + "".join(f"{k} = {v}\n" for k, v in MICRO.items())
        + "[train]\nbatch_size = 2\nmax_steps = 10\nwarmup_steps = 2\nlog_every = 1\nckpt_every = 100\n"
        'split = "all"\nval_split = ""\nnum_workers = 2\nshuffle_groups = 1\ndevice = "cpu"\n'
    )
    r = _torchrun("train", toml, "--data", small_ds, "--out", tmp_path / "a", timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    stop = tmp_path / "stop.toml"
    stop.write_text(toml.read_text() + "stop_at = 7\n")
    r = _torchrun("train", stop, "--data", small_ds, "--out", tmp_path / "b", timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    r = _torchrun("train", toml, "--data", small_ds, "--out", tmp_path / "b", "--resume", timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    la, lb = _losses(tmp_path / "a"), _losses(tmp_path / "b")
    assert [s for s, _ in la] == [s for s, _ in lb] == list(range(1, 11))  # one log (rank 0), every step once
    for (_, a), (_, b) in zip(la, lb):
        assert a == pytest.approx(b, rel=1e-5, abs=1e-6)
    rows = [json.loads(line) for line in (tmp_path / "a" / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["frames_per_s"] > 0 and not list((tmp_path / "a").glob(".tmp-*"))


def test_devices_precisions_and_accumulation(small_ds, tmp_path):
    base = TrainConfig(
        model="smart_tiny",
        overrides=MICRO,
        batch_size=2,
        max_steps=3,
        warmup_steps=1,
        log_every=1,
        split=None,
        val_split=None,
        num_workers=0,
    )
    for k, cfg in enumerate(
        [replace(base, device="auto"), replace(base, precision="bf16"), replace(base, accumulate=2, device="cpu")]
    ):
        res = train(cfg, small_ds, tmp_path / f"r{k}", progress=False)
        assert res["step"] == 3 and np.isfinite(res["loss"]), (cfg, res)
    if not torch.cuda.is_available():
        (tmp_path / "t.toml").write_text(TINY_TOML)
        r = smart("train", tmp_path / "t.toml", "--data", small_ds, "--out", tmp_path / "cuda", "--device", "cuda")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "CUDA is not available" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and not (tmp_path / "cuda").exists()


def test_run_folder_is_never_mixed_or_lost(small_ds, tmp_path):
    (tmp_path / "t.toml").write_text(TINY_TOML.replace("val_every = 3", "val_every = 0\nmax_val_frames = 4"))
    run = tmp_path / "run"
    r = smart("train", tmp_path / "t.toml", "--data", small_ds, "--out", run, "--resume")
    assert r.returncode == 2 and "no checkpoint to resume from" in r.stderr
    r = smart("train", tmp_path / "t.toml", "--data", small_ds, "--out", run, "--workers", "0")
    assert r.returncode == 0, r.stderr
    (run / "notes.txt").write_text("mine")
    before = (run / "last.pt").read_bytes()
    r = smart("train", tmp_path / "t.toml", "--data", small_ds, "--out", run)
    assert r.returncode == 2 and "already holds a run" in r.stderr and (run / "last.pt").read_bytes() == before
    r = smart("train", tmp_path / "t.toml", "--data", small_ds, "--out", run, "--overwrite", "--workers", "0")
    assert r.returncode == 0, r.stderr
    assert (run / "notes.txt").read_text() == "mine" and len(_losses(run)) == 6
    (tmp_path / "bad.toml").write_text(TINY_TOML.replace("[train]", "[trian]"))
    r = smart("train", tmp_path / "bad.toml", "--data", small_ds, "--out", tmp_path / "x")
    assert r.returncode == 2 and "unknown sections ['trian']" in r.stderr
    (tmp_path / "bad.toml").write_text(TINY_TOML.replace("batch_size = 2", 'batch_size = "2"'))
    r = smart("train", tmp_path / "bad.toml", "--data", small_ds, "--out", tmp_path / "x")
    assert r.returncode == 2 and "batch_size must be int" in r.stderr
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    r = smart("predict", tmp_path / "junk.pt", "--data", small_ds, "--out", tmp_path / "p.json")
    assert r.returncode == 2 and "not a smart checkpoint" in r.stderr and "Traceback" not in r.stderr


def test_ctrl_c_exits_130_and_the_resumed_run_matches(small_ds, tmp_path):
    toml = tmp_path / "t.toml"
    toml.write_text(
        TINY_TOML.replace("max_steps = 6", "max_steps = 20")
        .replace("val_every = 3", "val_every = 0")
        .replace("ckpt_every = 3", "ckpt_every = 4")
        + 'val_split = ""\nnum_workers = 1\n'
    )
    r = smart("train", toml, "--data", small_ds, "--out", tmp_path / "a")
    assert r.returncode == 0, r.stderr
    from tests.faults_support import interrupt_while_working

    metrics = tmp_path / "b" / "metrics.jsonl"

    def logged_steps() -> list[int]:
        lines = metrics.read_text().split("\n")[:-1] if metrics.is_file() else []  # complete lines only
        return [json.loads(line)["step"] for line in lines if line.strip()]

    # frozen when step 7 was logged, the child is checked to be short of step 20 before SIGINT reaches it
    r = interrupt_while_working(
        ["train", toml, "--data", small_ds, "--out", tmp_path / "b"],
        ready=lambda: len(logged_steps()) >= 7,
        still_working=lambda: max(logged_steps()) < 20,
    )
    assert r.returncode == 130 and "interrupted" in r.stderr, r.stderr[-2000:]
    assert not list((tmp_path / "b").glob(".tmp-*")) and not (tmp_path / "b" / "run.lock").exists()
    r = smart("train", toml, "--data", small_ds, "--out", tmp_path / "b", "--resume")
    assert r.returncode == 0, r.stderr
    la, lb = _losses(tmp_path / "a"), _losses(tmp_path / "b")
    assert [s for s, _ in lb] == list(range(1, 21))
    assert all(a == pytest.approx(b, rel=1e-5, abs=1e-6) for (_, a), (_, b) in zip(la, lb))


def test_train_predict_eval_priors_cli(small_ds, tmp_path):
    pipe = tmp_path / "t.toml"
    pipe.write_text(TINY_TOML)
    r = smart("train", pipe, "--data", small_ds, "--out", tmp_path / "run", "--workers", "1")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [x["step"] for x in rows if "loss" in x] == [1, 2, 3, 4, 5, 6] and any("val" in x for x in rows)
    assert (tmp_path / "run" / "last.pt").is_file()
    assert list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))  # [train] tensorboard = true by default
    r = smart("calibrate", tmp_path / "run", "--data", small_ds, "--split", "train", "--frames", "6")
    assert r.returncode == 0, r.stderr
    cal = json.loads((tmp_path / "run" / "topology_calibration.json").read_text())
    assert cal["split"] == "train" and cal["n_frames"] == 6 and 0 < cal["threshold"] < 1
    r = smart(
        "predict",
        tmp_path / "run",
        "--data",
        small_ds,
        "--split",
        "val",
        "--out",
        tmp_path / "pred.json",
        "--workers",
        "0",
    )
    assert r.returncode == 0, r.stderr
    assert f"topology threshold {cal['threshold']:g}" in r.stderr and "frames/s" in r.stderr
    r2 = smart(
        "predict",
        tmp_path / "run",
        "--data",
        small_ds,
        "--split",
        "val",
        "--out",
        tmp_path / "pred2.json",
        "--workers",
        "2",
        "--device",
        "auto",
    )
    assert r2.returncode == 0, r2.stderr
    assert (tmp_path / "pred.json").read_bytes() == (tmp_path / "pred2.json").read_bytes()
    assert "junction connectors, border snap 1.5 m" in r2.stderr  # the run's [predict] defaults
    snap, bare = tmp_path / "pred_snap.json", tmp_path / "pred_plain.json"
    r3 = smart("predict", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", snap, "--workers", "0",
               "--no-junction-connectors")  # fmt: skip
    assert r3.returncode == 0, r3.stderr
    assert "border snap 1.5 m" in r3.stderr and "junction connectors" not in r3.stderr
    r3 = smart("predict", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", bare, "--workers", "0",
               "--no-junction-connectors", "--border-snap-m", "0")  # fmt: skip
    assert r3.returncode == 0 and "border snap" not in r3.stderr, r3.stderr
    r4 = smart("predict", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", tmp_path / "p4.json",
               "--field-rescore", "0.5")  # fmt: skip
    assert r4.returncode == 2 and "--field-rescore" in r4.stderr and not (tmp_path / "p4.json").exists()
    from smartmodel.model.postprocess.border_snap import snap_ends_to_border

    plain, snapped = (json.loads(f.read_text()) for f in (bare, snap))
    for fid, frame in plain.items():  # the CLI applies the same rule as the module (up to the file's 1 mm rounding)
        lanes = np.array([lane["points"] for lane in frame["lane_centerline"]])
        got = np.array([lane["points"] for lane in snapped[fid]["lane_centerline"]])
        np.testing.assert_allclose(got, snap_ends_to_border(lanes, 1.5), atol=5e-3)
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
    from smartmodel.data.samples import collate, encode_row
    from smartmodel.inference.priors import SmartPrior

    feats = SmartPrior.from_export(tmp_path / "priors", [fid])
    assert feats.shape == (1, 64, 50, 25)
    prior = SmartPrior(tmp_path / "run")
    mc = prior.config
    loader, _ = inference_loader(small_ds, "val", None, mc, 1, 0, frame_ids={fid})
    batch = next(iter(loader))
    q = prior.bev_queries(batch)
    tokens, pos = prior.memory(batch)
    assert q.shape == (1, 50 * 25, 64) and tokens.shape == pos.shape == (1, 1250, 64)
    np.testing.assert_allclose(q[0].T.reshape(64, 50, 25).numpy(), feats[0].numpy(), atol=2e-2, rtol=1e-2)
    assert collate and encode_row  # the public sample API stays importable
    r = smart("train", pipe, "--data", small_ds, "--out", tmp_path / "run", "--max-steps", "8", "--resume")
    assert r.returncode == 0, r.stderr
    r = smart("predict", tmp_path / "run", "--data", small_ds, "--split", "val", "--out", tmp_path / "p3.json")
    assert r.returncode == 2 and "another checkpoint" in r.stderr  # trained further: calibrate again


def _duplicated(src: Path, dst: Path, copies: int) -> Path:
    """``src`` with every shard written ``copies`` times under new frame ids: the same frames, ``copies``× as many."""
    dst.mkdir()
    manifest = json.loads((src / "manifest.json").read_text())
    shards = []
    for k in range(copies):
        for s in manifest["shards"]:
            table = pq.read_table(src / s["path"])
            ids = [f"{f}_copy{k}" for f in table.column("frame_id").to_pylist()]
            table = table.set_column(
                table.schema.get_field_index("frame_id"), "frame_id", __import__("pyarrow").array(ids)
            )
            rel = f"shards/copy{k}-{Path(s['path']).name}"
            (dst / rel).parent.mkdir(exist_ok=True)
            pq.write_table(table, dst / rel, row_group_size=8, compression="zstd")
            shards.append({**s, "path": rel})
    (dst / "manifest.json").write_text(json.dumps({**manifest, "shards": shards}))
    return dst


def _peak_tree_rss_mb(cmd: list[str]) -> tuple[int, float]:
    """Run ``cmd``; the highest summed RSS of the process and all its descendants, sampled every 0.2 s."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = 0
    while proc.poll() is None:
        children = {proc.pid: 0}
        for p in os.listdir("/proc"):
            if p.isdigit():
                try:
                    stat = Path(f"/proc/{p}/stat").read_text()
                    ppid = int(stat.rsplit(")", 1)[1].split()[1])
                    children[int(p)] = ppid
                except (OSError, IndexError, ValueError):
                    pass
        tree, grew = {proc.pid}, True
        while grew:
            more = {c for c, pp in children.items() if pp in tree} - tree
            grew, tree = bool(more), tree | more
        total = 0
        for pid in tree:
            try:
                for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
            except OSError:
                pass
        peak = max(peak, total)
        time.sleep(0.2)
    return proc.returncode, peak / 1024


def test_memory_is_bounded_by_the_loader_not_the_dataset(small_ds, tmp_path):
    """Sizes of the sample (176 frames) and 10× that, from copies of the 33 real frames; the old in-memory loader
    held ≈ 0.3 MB a frame at smart_tiny's input size, ≈ 0.5 GB more for the large one."""
    small = _duplicated(small_ds, tmp_path / "small", 5)
    large = _duplicated(small_ds, tmp_path / "large", 50)
    toml = tmp_path / "t.toml"
    toml.write_text(
        '[model]\nconfig = "smart_tiny"\n[train]\nbatch_size = 4\nmax_steps = 12\nwarmup_steps = 2\n'
        'log_every = 5\nckpt_every = 100\nsplit = "all"\nval_split = ""\nnum_workers = 2\n'
    )
    peaks = {}
    for name, ds in (("small", small), ("large", large)):
        rc, peaks[name] = _peak_tree_rss_mb(
            [
                sys.executable,
                "-m",
                "smartmodel.cli",
                "train",
                str(toml),
                "--data",
                str(ds),
                "--out",
                str(tmp_path / f"run_{name}"),
            ]
        )
        assert rc == 0
    assert RowGroupIndex.build(large, None).num_rows == 10 * RowGroupIndex.build(small, None).num_rows
    assert abs(peaks["large"] - peaks["small"]) < 0.25 * peaks["small"], peaks


def test_budget_schedule_ends_annealed_when_the_budget_stops_the_run(small_ds, tmp_path):
    cfg = TrainConfig(
        model="smart_tiny",
        overrides=MICRO,
        batch_size=2,
        max_steps=100_000,
        warmup_steps=2,
        log_every=1,
        split=None,
        val_split=None,
        num_workers=0,
        lr=1e-3,
        max_minutes=0.15,
        schedule="budget",
        budget_clock="cpu",  # a busy machine must not eat the warm-up
    )
    train(cfg, small_ds, tmp_path / "run", progress=False)
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert "stopped" in rows[-1] and rows[-2]["step"] < 100_000
    lrs = [r["lr"] for r in rows if "lr" in r]
    assert max(lrs) > 0.5e-3 and lrs[-1] < 0.1e-3  # warmed up, then decayed with the clock to (almost) nothing
    assert all(b <= a + 1e-12 for a, b in zip(lrs[2:], lrs[3:]))
    with pytest.raises(Exception, match="budget"):
        replace(cfg, max_minutes=0.0)
    with pytest.raises(Exception, match="budget_clock 'gpu'"):
        replace(cfg, budget_clock="gpu")


def test_a_cpu_budget_clock_does_not_count_time_spent_waiting():
    import time

    from smartmodel.train.schedule import BudgetClock

    wall, cpu = BudgetClock(1.0, offset_s=5.0), BudgetClock(1.0, offset_s=5.0, kind="cpu")
    time.sleep(0.3)
    assert wall.elapsed_s() >= 5.3 and cpu.elapsed_s() < 5.1
    t = time.process_time()
    while time.process_time() - t < 0.2:  # busy work counts on both
        pass
    assert cpu.elapsed_s() >= 5.2 and 0 < cpu.fraction() < 1


def test_dense_heads_alone_drive_their_loss_down_on_real_frames(small_ds, tmp_path):
    torch.set_num_threads(1)
    ids = sorted(json.loads((small_ds / "splits.json").read_text())["train"])
    dense_only = dict(modality="sat", dense_aux=True, w_cls=0.0, w_pts=0.0, w_topo=0.0, image_h=128, image_w=64)
    cfg = TrainConfig(
        model="smart_tiny",
        overrides=dense_only,
        max_steps=200,
        split=None,
        val_split=None,
        batch_size=2,
        lr=2e-3,
        warmup_steps=10,
        log_every=10,
        ckpt_every=10_000,
        num_workers=0,
    )
    train(cfg, small_ds, tmp_path / "run", frame_ids={ids[0], ids[len(ids) // 2]}, progress=False)
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    first, last = rows[0], rows[-1]
    for k in ("loss_dense_heat", "loss_dense_dir", "loss_dense_offset", "loss_dense_ends"):
        assert last[k] < 0.6 * first[k], (k, first[k], last[k])
    model, mc, _ = load_model(tmp_path / "run")
    assert mc.dense_hw == (32, 16) and "dense" not in model(
        next(iter(inference_loader(small_ds, None, None, mc, 1, 0)[0]))
    )  # eval mode: the dense heads are a training signal only


def test_smart_paper_with_its_recipe_learns_on_cpu_before_a_gpu_sees_it(small_ds, tmp_path):
    """The paper-size configuration with its recipe (ResNet-50, D 256, 200 queries, 6 decoder layers, dense heads,
    48 traced proposals) runs forward and backward at full size on a batch of 2 (every trained parameter gets a
    finite gradient), then overfits 4 real frames at a reduced input, BEV grid and query count (the same modules
    and widths; one full-size step takes ≈ 8 s on 2 CPU threads, most of it in the two [B, Q, Q, 256] pair MLPs of
    the topology heads at Q = 200 + 48): the loss at least halves within a fixed number of steps."""
    torch.set_num_threads(1)
    from smartmodel.model.build import build

    cfg = get_config("smart_paper", modality="both")
    assert cfg.dense_aux and cfg.sat_proposals == 48 and cfg.backbone == "resnet50" and cfg.decoder_layers == 6
    ids = sorted(json.loads((small_ds / "splits.json").read_text())["train"])[:4]
    model, criterion, _ = build(cfg)
    loader, _ = inference_loader(small_ds, None, None, cfg, 2, 0, frame_ids=set(ids[:2]))
    batch = next(iter(loader))
    model.train()
    losses = criterion(model(batch), batch["targets"])
    losses["loss"].backward()
    assert torch.isfinite(losses["loss"]) and "loss_dense_heat" in losses
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert sum(g is not None for g in grads) > 0.9 * len(grads)
    assert all(torch.isfinite(g).all() for g in grads if g is not None)
    small = dict(image_h=128, image_w=64, bev_h=40, bev_w=20, dropout=0.0, num_queries=50)
    tcfg = TrainConfig(
        model="smart_paper",
        overrides={"modality": "both", **small},
        max_steps=PAPER_STEPS,
        split=None,
        val_split=None,
        batch_size=2,
        lr=1e-3,
        warmup_steps=2,
        log_every=1,
        ckpt_every=10_000,
        num_workers=0,
        cache_samples=4,
        device="cpu",
        tensorboard=False,
    )
    train(tcfg, small_ds, tmp_path / "run", frame_ids=set(ids), progress=False)
    steps = [loss for _, loss in _losses(tmp_path / "run")]
    assert len(steps) == PAPER_STEPS and all(np.isfinite(steps))
    assert min(steps[-3:]) <= 0.5 * steps[0], steps


def test_init_weights_starts_a_fresh_run_from_another_runs_weights(small_ds, tmp_path):
    cfg = TrainConfig(**MICRO_RUN, max_steps=4, warmup_steps=1, num_workers=0)
    train(cfg, small_ds, tmp_path / "base", progress=False)
    base = torch.load(tmp_path / "base" / "last.pt", weights_only=True)
    # zero steps of training would be a copy; one step at lr 0 is one too (fresh optimiser, same weights)
    tuned_cfg = replace(cfg, init_weights=str(tmp_path / "base"), max_steps=1, lr=0.0, warmup_steps=0)
    train(tuned_cfg, small_ds, tmp_path / "tuned", progress=False)
    tuned = torch.load(tmp_path / "tuned" / "last.pt", weights_only=True)
    assert tuned["step"] == 1  # a new run: its own step count, optimiser and schedule
    for k, v in base["model"].items():
        if v.dtype.is_floating_point and "running" not in k and "num_batches" not in k:
            assert torch.equal(v, tuned["model"][k]), k
    record = json.loads((tmp_path / "tuned" / "init_weights.json").read_text())
    assert record["step"] == 4 and record["checkpoint"].endswith("last.pt") and len(record["sha256"]) == 64
    fresh = train(replace(cfg, max_steps=1, lr=0.0, warmup_steps=0), small_ds, tmp_path / "fresh", progress=False)
    assert fresh["loss"] != pytest.approx(_losses(tmp_path / "tuned")[-1][1])  # the start is what differs
    # another model (here: a different modality) is refused with one line naming the first tensor that differs
    other = replace(cfg, overrides={**MICRO, "modality": "sd"}, init_weights=str(tmp_path / "base"))
    with pytest.raises(DataError, match=r"init_weights holds another model .* tensors differ, first "):
        train(other, small_ds, tmp_path / "other", progress=False)
    with pytest.raises(DataError, match="init_weights names no checkpoint"):
        train(replace(cfg, init_weights=str(tmp_path / "nowhere")), small_ds, tmp_path / "lost", progress=False)
    with pytest.raises(DataError, match="names this run's own checkpoint"):
        train(replace(cfg, init_weights=str(tmp_path / "base")), small_ds, tmp_path / "base", overwrite=True)
    r = smart("train", "--help")
    assert "--init-weights" in r.stdout
