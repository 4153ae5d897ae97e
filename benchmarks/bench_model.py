"""Benchmark: SMART forward latency per frame on CPU (smart_paper, smart_small, smart_tiny) and training
frames per second; the same on a GPU when one is available.

Baseline, measured in the same run: the topology head built the straightforward way — the pair tensor
[B, Q, Q, 2D] concatenated and pushed through the first linear layer — against the decomposed head
(W_a a_i + W_b b_j, broadcast add) that the model uses.

    .venv/bin/python benchmarks/bench_model.py [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import torch

from smartmodel.config import get_config
from smartmodel.model.build import build


def batch_for(cfg, b: int, device):
    g = torch.Generator().manual_seed(0)
    batch = {
        "image": torch.rand(b, 3, cfg.image_h, cfg.image_w, generator=g),
        "sd_points": torch.rand(b, cfg.sd_max_polylines, 11, 2, generator=g) * 2 - 1,
        "sd_attrs": torch.rand(b, cfg.sd_max_polylines, 13, generator=g),
        "sd_mask": torch.rand(b, cfg.sd_max_polylines, generator=g) > 0.5,
        "proposals": torch.rand(b, 64, 11, 3, generator=g),
        "proposal_mask": torch.rand(b, 64, generator=g) > 0.3,
        "proposal_conf": torch.rand(b, 64, generator=g),
        "proposal_topology": (torch.rand(b, 64, 64, generator=g) > 0.9).float(),
    }
    batch = {k: v.to(device) for k, v in batch.items()}
    batch["targets"] = [{"points": torch.rand(30, 11, 3, generator=g).to(device), "topology": (torch.rand(30, 30, generator=g) > 0.9).float().to(device)} for _ in range(b)]
    return batch


def timed(fn, repeats: int, device) -> float:
    fn()
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    if device.type == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    devices = [torch.device("cpu")] + ([torch.device("cuda")] if torch.cuda.is_available() else [])
    for device in devices:
        for name, repeats in (("smart_tiny", 5), ("smart_small", 3), ("smart_paper", 1)):
            cfg = get_config(name)
            model, crit, _ = build(cfg)
            model.to(device).eval()
            batch = batch_for(cfg, 1, device)
            with torch.no_grad():
                lat = timed(lambda: model(batch), repeats, device)
            model.train()
            tb = batch_for(cfg, 2, device)
            opt = torch.optim.AdamW(model.parameters(), 1e-4)

            def step():
                opt.zero_grad()
                crit(model(tb), tb["targets"])["loss"].backward()
                opt.step()

            st = timed(step, max(1, repeats // 2), device)
            params = sum(p.numel() for p in model.parameters()) / 1e6
            print(f"{device.type:4s} {name:12s} {params:6.1f} M params  forward {lat * 1e3:8.1f} ms/frame  training {2 / st:6.2f} frames/s (batch 2)")
    # topology head: decomposed vs concatenated pair tensor
    d, q = 256, 200
    x = torch.randn(1, q, d)
    w_a, w_b = torch.nn.Linear(d, d), torch.nn.Linear(d, d, bias=False)
    w_cat = torch.nn.Linear(2 * d, d)
    with torch.no_grad():
        t_dec = timed(lambda: torch.relu(w_a(x).unsqueeze(2) + w_b(x).unsqueeze(1)), 5, torch.device("cpu"))
        t_cat = timed(lambda: torch.relu(w_cat(torch.cat([x.unsqueeze(2).expand(-1, -1, q, -1), x.unsqueeze(1).expand(-1, q, -1, -1)], -1))), 5, torch.device("cpu"))
    print(f"topology head first layer (Q={q}, D={d}): decomposed {t_dec * 1e3:.1f} ms vs concatenated pairs {t_cat * 1e3:.1f} ms -> {t_cat / t_dec:.1f}x")
    if len(devices) == 1:
        print("no GPU here: GPU figures need a machine with CUDA (run this script there)")


if __name__ == "__main__":
    main()
