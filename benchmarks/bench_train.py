"""Training throughput: the data loader (frames/s with 0, 1, 2 workers) beside the model's own training rate.

    python benchmarks/bench_train.py [--data out/sample] [--configs smart_tiny smart_small smart_paper]
        [--modality both] [--device auto]

For each model configuration:
* loader: frames/s of ``BatchStream`` batches (row-group reads, JPEG decode, SD encoding, SD proposals) through a
  DataLoader with 0, 1 and 2 workers, no model — the baseline is 0 workers (decoding in the training process);
* model: frames/s of training steps on batches already in memory (no loading), on ``--device``;
* end to end: frames/s of ``train_one_step`` fed by the DataLoader with 0, 1, 2 workers, and which side is the
  bottleneck (the loader when the end-to-end rate sits near the loader's rate, else the model);
* the projected wall time of the paper's schedule (810k frames × 8 epochs) from the measured rates: on this
  device, and, for 1 and 8 GPUs, the bound the loader sets with the given workers per GPU;
* object store (first configuration): loader frames/s per worker with the same shards served by a loopback S3
  server (moto's server mode on 127.0.0.1, the test extra) beside local disk, in the same run, and their ratio
  (``--no-s3`` leaves it out).
Dataset: ``--data`` (default out/sample, built with ``make dataset`` if missing).
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import time
from pathlib import Path

import torch

from smartmodel.config import get_config
from smartmodel.data.batch_plans import ShuffledPlan
from smartmodel.data.batch_stream import BatchStream, EncodeSettings, make_loader
from smartmodel.data.shard_index import RowGroupIndex
from smartmodel.model.build import build
from smartmodel.train.device import grad_scaler, resolve_device, to_device
from smartmodel.train.engine import train_one_step
from smartmodel.train.schedule import make_optimizer

PAPER_FRAMES, PAPER_EPOCHS = 810_000, 8


def ensure_dataset(data: Path) -> None:
    if not (data / "manifest.json").is_file():
        subprocess.run(
            [sys.executable, "-m", "smartmodel.cli", "dataset", "build", "pipelines/sample.toml", "--out", str(data)],
            check=True,
        )


def stream_for(data: Path | str, cfg, batch: int, steps: int) -> BatchStream:
    index = RowGroupIndex.build(data, None)
    return BatchStream(
        index,
        ShuffledPlan(index, batch, 0, mix_groups=4),
        range(steps),
        EncodeSettings.for_model(cfg),  # the recipe's inputs: dense targets for sat / both, SD proposals
        rot180_prob=0.5,
    )


def loader_rate(stream: BatchStream, workers: int) -> float:
    it = iter(make_loader(stream, workers, prefetch=4))
    first = next(it)  # worker start-up is not throughput
    t0, n = time.perf_counter(), 0
    for b in it:
        n += len(b["frame_ids"])
    dt = time.perf_counter() - t0
    return n / dt if n else len(first["frame_ids"]) / dt


def model_rate(cfg, batches: list[dict], device, precision: str, steps: int) -> float:
    torch.manual_seed(0)
    model, crit, _ = build(cfg)
    model.to(device).train()
    opt, sched = make_optimizer(model, 1e-3, 0.5, 1e-4, 2, 1000)
    scaler = grad_scaler(device, precision)
    kw = {"device": device, "precision": precision, "grad_clip": 1.0, "seed": 0}
    batches = [to_device(b, device) for b in batches]
    train_one_step(model, crit, opt, sched, scaler, [batches[0]], **kw, step=0)  # warm-up
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    sync()
    t0 = time.perf_counter()
    for k, b in zip(range(steps), itertools.cycle(batches)):
        train_one_step(model, crit, opt, sched, scaler, [b], **kw, step=k + 1)
    sync()
    return steps * len(batches[0]["frame_ids"]) / (time.perf_counter() - t0)


def end_to_end_rate(cfg, stream: BatchStream, workers: int, device, precision: str) -> float:
    torch.manual_seed(0)
    model, crit, _ = build(cfg)
    model.to(device).train()
    opt, sched = make_optimizer(model, 1e-3, 0.5, 1e-4, 2, 1000)
    scaler = grad_scaler(device, precision)
    kw = {"device": device, "precision": precision, "grad_clip": 1.0, "seed": 0}
    it = iter(make_loader(stream, workers, prefetch=4, pin_memory=device.type == "cuda"))
    train_one_step(model, crit, opt, sched, scaler, [next(it)], **kw, step=0)
    t0, n = time.perf_counter(), 0
    for k, b in enumerate(it):
        train_one_step(model, crit, opt, sched, scaler, [b], **kw, step=k + 1)
        n += len(b["frame_ids"])
    if device.type == "cuda":
        torch.cuda.synchronize()
    return n / (time.perf_counter() - t0)


def object_store_rows(data: Path, cfg, batch: int, steps: int) -> None:
    """Loader frames/s per worker: the dataset's shards from a loopback S3 server vs from local disk."""
    try:
        from moto.server import ThreadedMotoServer
    except ImportError:
        print("\nobject store: skipped (pip install 'moto[server]', the test extra)")
        return
    import logging

    import pyarrow.fs as pafs

    logging.getLogger("werkzeug").setLevel(logging.ERROR)
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
    server.start()
    host, port = server.get_host_and_port()
    env = {
        "AWS_ENDPOINT_URL": f"http://{host}:{port}",
        "AWS_ACCESS_KEY_ID": "bench",
        "AWS_SECRET_ACCESS_KEY": "bench-secret",
        "AWS_REGION": "us-east-1",
    }
    os.environ.update(env)  # the DataLoader's workers inherit it
    fs = pafs.S3FileSystem(
        access_key="bench", secret_key="bench-secret", endpoint_override=f"{host}:{port}", scheme="http",
        region="us-east-1", allow_bucket_creation=True,
    )  # fmt: skip
    fs.create_dir("bench")
    files = [data / "manifest.json", *sorted((data / "shards").glob("*.parquet"))]
    for f in files:
        with fs.open_output_stream(f"bench/ds/{f.relative_to(data).as_posix()}") as out:
            out.write(f.read_bytes())
    uri = "s3://bench/ds"
    print(f"\nobject store ({cfg.name}): the same {len(files) - 1} shards on local disk and on a loopback S3 server")
    print("| workers | local disk frames/s per worker | loopback S3 frames/s per worker | S3 / local |")
    print("| --- | --- | --- | --- |")
    try:
        for w in (1, 2):
            local = loader_rate(stream_for(data, cfg, batch, steps * 2 + 1), w) / w
            remote = loader_rate(stream_for(uri, cfg, batch, steps * 2 + 1), w) / w
            print(f"| {w} | {local:.1f} | {remote:.1f} | {remote / local:.2f}× |")
    finally:
        server.stop()
        for k in env:
            os.environ.pop(k, None)


def hours(frames_per_s: float) -> float:
    return PAPER_FRAMES * PAPER_EPOCHS / max(frames_per_s, 1e-9) / 3600


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("out/sample"))
    ap.add_argument("--configs", nargs="+", default=["smart_tiny", "smart_small", "smart_paper"])
    ap.add_argument("--modality", default="both", help="the recipe of this modality (config.MODALITY_RECIPE)")
    ap.add_argument("--device", default="auto")
    ap.add_argument("--precision", default="fp32")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--steps", type=int, default=10, help="timed steps per measurement")
    ap.add_argument("--workers-per-gpu", type=int, default=8, help="for the loader bound of the GPU projection")
    ap.add_argument("--no-s3", action="store_true", help="leave out the loopback-S3 loader row")
    args = ap.parse_args()
    ensure_dataset(args.data)
    device = resolve_device(args.device)
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)) if device.type == "cpu" else torch.get_num_threads())
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else f"CPU, {torch.get_num_threads()} threads"
    print(
        f"device: {name}; dataset {args.data} ({RowGroupIndex.build(args.data, None).num_rows} frames); "
        f"batch {args.batch}; {args.precision}"
    )
    for cname in args.configs:
        cfg = get_config(cname, modality=args.modality)
        steps = args.steps if cname != "smart_paper" or device.type == "cuda" else max(2, args.steps // 5)
        loader = {w: loader_rate(stream_for(args.data, cfg, args.batch, steps * 2 + 1), w) for w in (0, 1, 2)}
        mem = list(make_loader(stream_for(args.data, cfg, args.batch, 3), 0))
        model = model_rate(cfg, mem, device, args.precision, steps)
        e2e = {
            w: end_to_end_rate(cfg, stream_for(args.data, cfg, args.batch, steps + 1), w, device, args.precision)
            for w in (0, 1, 2)
        }
        n_params = sum(p.numel() for p in build(cfg)[0].parameters()) / 1e6
        print(f"\n{cname}, {args.modality} ({n_params:.1f} M parameters)")
        print("| workers | loader frames/s | per worker | vs 0 workers | end-to-end training frames/s | bottleneck |")
        print("| --- | --- | --- | --- | --- | --- |")
        for w in (0, 1, 2):
            per = loader[w] / max(w, 1)
            bottleneck = "loader" if e2e[w] < 0.8 * model and loader[w] < 1.25 * model else "model"
            print(f"| {w} | {loader[w]:.1f} | {per:.1f} | {loader[w] / loader[0]:.2f}× | {e2e[w]:.1f} | {bottleneck} |")
        print(f"model alone (batches in memory): {model:.1f} frames/s on {name}")
        best = max(e2e.values())
        per_worker = max(loader[1], loader[2] / 2)
        bound = per_worker * args.workers_per_gpu
        print(
            f"paper schedule ({PAPER_FRAMES:,} frames × {PAPER_EPOCHS} epochs): {hours(best):,.0f} h here at "
            f"{best:.1f} frames/s; loader bound with {args.workers_per_gpu} workers per GPU at {per_worker:.1f} "
            f"frames/s per worker: ≥ {hours(bound):.1f} h on 1 GPU, ≥ {hours(8 * bound):.1f} h on 8 GPUs "
            f"(the GPU's own model rate adds to this: measure it on the card)"
        )
        if cname == args.configs[0] and not args.no_s3:
            object_store_rows(args.data, cfg, args.batch, steps)


if __name__ == "__main__":
    main()
