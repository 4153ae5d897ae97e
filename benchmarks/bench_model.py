"""Benchmark: SMART forward latency per frame on CPU, the inference path against the slow path,
at batch 1 and batch 8 (what `smart predict` uses); training frames per second; the same on a GPU when there is one.

Baselines, measured in the same run:
* forward: the slow path of the same model and weights (``model.slow_path.use_slow_path``: BEV
  fusion over all cells at once with input-independent work redone per call, the decoder projecting the whole
  BEV map in every layer, the full ``[B, Q, Q, C]`` topology pair tensor). Both are timed alternately, best of
  ``--repeats``; wall and CPU seconds per frame, and the largest output difference (weights perturbed at random
  so that every path matters: scores and topology as probabilities, points normalised);
* topology head: the pair tensor ``[B, Q, Q, 2D]`` concatenated and pushed through the first linear layer,
  against the decomposed head (W_a a_i + W_b b_j, broadcast add) that the model uses.

    .venv/bin/python benchmarks/bench_model.py [--threads 2] [--configs smart_paper] [--batches 1,8] [--no-training]
"""

from __future__ import annotations

import argparse
import time

import torch

from smartmodel.config import get_config
from smartmodel.model.build import build
from smartmodel.model.slow_path import use_slow_path


def batch_for(cfg, b: int, device):
    g = torch.Generator().manual_seed(0)
    m = cfg.sd_max_polylines
    batch = {
        "image": torch.rand(b, 3, cfg.image_h, cfg.image_w, generator=g),
        "sd_points": torch.rand(b, m, 11, 2, generator=g) * 2 - 1,
        "sd_attrs": torch.rand(b, m, 13, generator=g),
        "sd_mask": torch.rand(b, m, generator=g) > 0.5,
        "proposals": torch.rand(b, 64, 11, 3, generator=g),
        "proposal_mask": torch.rand(b, 64, generator=g) > 0.3,
        "proposal_conf": torch.rand(b, 64, generator=g),
        "proposal_topology": (torch.rand(b, 64, 64, generator=g) > 0.9).float(),
    }
    batch = {k: v.to(device) for k, v in batch.items()}
    batch["targets"] = [
        {
            "points": torch.rand(30, 11, 3, generator=g).to(device),
            "topology": (torch.rand(30, 30, generator=g) > 0.9).float().to(device),
        }
        for _ in range(b)
    ]
    return batch


def perturb(model: torch.nn.Module, seed: int = 0) -> None:
    """Random weights everywhere (the initialisation zeroes offsets, attention weights and the point head)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if "bn" not in name and "norm" not in name and "downsample.1" not in name:
                p.add_(torch.randn(p.shape, generator=g) * 0.02)


def output_difference(a: dict, b: dict) -> float:
    return max(
        float((a["pred_logits"].sigmoid() - b["pred_logits"].sigmoid()).abs().max()),
        float((a["pred_points"] - b["pred_points"]).abs().max()),
        float((a["pred_topology"].sigmoid() - b["pred_topology"].sigmoid()).abs().max()),
    )


def timed(fn, repeats: int, device) -> tuple[float, float]:
    """Best (wall s, CPU s) of ``repeats`` calls after one warm-up."""
    fn()
    best_wall = best_cpu = float("inf")
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize()
        best_wall, best_cpu = min(best_wall, time.perf_counter() - t0), min(best_cpu, time.process_time() - c0)
    return best_wall, best_cpu


def forward_rows(name: str, batches: list[int], repeats: int, device) -> None:
    cfg = get_config(name)
    torch.manual_seed(0)
    model, _, _ = build(cfg)
    perturb(model)
    model.to(device).eval()
    for b in batches:
        batch = batch_for(cfg, b, device)
        times, outs = {}, {}
        with torch.inference_mode():
            for slow in (True, False):
                use_slow_path(model, slow)
                outs[slow] = model(batch)
                times[slow] = timed(lambda: model(batch), repeats, device)
        use_slow_path(model, False)
        (rw, rc), (fw, fc) = times[True], times[False]
        print(
            f"{device.type:4s} {name:12s} batch {b}: forward {fw / b:6.3f} s/frame wall, {fc / b:6.3f} CPU "
            f"| slow path {rw / b:6.3f} wall, {rc / b:6.3f} CPU -> {rw / fw:4.1f}x wall, {rc / fc:4.1f}x CPU "
            f"| max |Δ| {output_difference(outs[True], outs[False]):.1e}",
            flush=True,
        )


def training_row(name: str, repeats: int, device) -> None:
    cfg = get_config(name)
    model, crit, _ = build(cfg)
    model.to(device).train()
    tb = batch_for(cfg, 2, device)
    opt = torch.optim.AdamW(model.parameters(), 1e-4)

    def step():
        opt.zero_grad()
        crit(model(tb), tb["targets"])["loss"].backward()
        opt.step()

    wall, _ = timed(step, repeats, device)
    params = sum(p.numel() for p in model.parameters()) / 1e6
    print(
        f"{device.type:4s} {name:12s} {params:6.1f} M params  training {2 / wall:6.2f} frames/s (batch 2)", flush=True
    )


def topology_head_row() -> None:
    d, q = 256, 200
    x = torch.randn(1, q, d)
    w_a, w_b = torch.nn.Linear(d, d), torch.nn.Linear(d, d, bias=False)
    w_cat = torch.nn.Linear(2 * d, d)
    cpu = torch.device("cpu")

    def concatenated():
        pairs = torch.cat([x.unsqueeze(2).expand(-1, -1, q, -1), x.unsqueeze(1).expand(-1, q, -1, -1)], -1)
        return torch.relu(w_cat(pairs))

    with torch.no_grad():
        t_dec, _ = timed(lambda: torch.relu(w_a(x).unsqueeze(2) + w_b(x).unsqueeze(1)), 5, cpu)
        t_cat, _ = timed(concatenated, 5, cpu)
    print(
        f"topology head first layer (Q={q}, D={d}): decomposed {t_dec * 1e3:.1f} ms vs concatenated pairs "
        f"{t_cat * 1e3:.1f} ms -> {t_cat / t_dec:.1f}x"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--configs", default="smart_paper", help="comma-separated names for the forward rows")
    ap.add_argument("--batches", default="1,8")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--no-training", action="store_true", help="skip the training and topology-head rows")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(
        f"{args.threads} threads; best of {args.repeats}; on a shared machine wall times are noisy, CPU times "
        "less so (goal: smart_paper ≤ 0.5 s a frame at batch 8 on 2 threads)"
    )
    devices = [torch.device("cpu")] + ([torch.device("cuda")] if torch.cuda.is_available() else [])
    batches = [int(b) for b in args.batches.split(",")]
    for device in devices:
        for name in args.configs.split(","):
            forward_rows(name, batches, args.repeats, device)
        if not args.no_training:
            for name in ("smart_tiny", "smart_small", "smart_paper"):
                training_row(name, 1, device)
    if not args.no_training:
        topology_head_row()
    if len(devices) == 1:
        print("no GPU here: GPU figures need a machine with CUDA (run this script there)")


if __name__ == "__main__":
    main()
