"""The SD geometry field (``model.sd_field``) per training batch: over the batch's valid polylines only
(``compact``, what the model runs) against every one of the 64 slots (the baseline, measured in the same run), on
real batches of a dataset's frames.

    python benchmarks/bench_sd_field.py [--data out/sample] [--batches 20]

One CPU thread (the ablation's protocol). The two fields are checked equal before they are timed.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402

from smartmodel.config import get_config  # noqa: E402
from smartmodel.data.batch_stream import inference_loader  # noqa: E402
from smartmodel.model.positional import bev_grid_positions  # noqa: E402
from smartmodel.model.sd_field import sd_geometry  # noqa: E402


def seconds_per_batch(batches: list[dict], cells: torch.Tensor, compact: bool, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for b in batches:
            sd_geometry(b["sd_points"], b["sd_attrs"], b["sd_mask"], cells, compact=compact)
        best = min(best, (time.perf_counter() - t0) / len(batches))
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=Path("out/sample"))
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--batch-size", type=int, default=4)
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = get_config("smart_small")
    loader, _ = inference_loader(
        args.data, None, None, cfg, batch_size=args.batch_size, workers=0, limit=args.batches * args.batch_size
    )
    batches = list(loader)
    cells = bev_grid_positions(cfg.bev_h, cfg.bev_w)
    for b in batches:
        full = sd_geometry(b["sd_points"], b["sd_attrs"], b["sd_mask"], cells, compact=False)
        fast = sd_geometry(b["sd_points"], b["sd_attrs"], b["sd_mask"], cells)
        assert torch.equal(full, fast), "the compact field differs from the full one"
    valid = torch.cat([b["sd_mask"].sum(1) for b in batches]).float()
    base = seconds_per_batch(batches, cells, compact=False)
    fast = seconds_per_batch(batches, cells, compact=True)
    print(
        f"{len(batches)} batches of {args.batch_size} frames from {args.data}: valid SD polylines per frame "
        f"{valid.mean():.1f} (max {int(valid.max())}) of {cfg.sd_max_polylines} slots"
    )
    print(f"SD field, every slot (baseline): {base * 1e3:.1f} ms per batch")
    print(f"SD field, valid polylines only:  {fast * 1e3:.1f} ms per batch  ({base / fast:.1f}× faster)")


if __name__ == "__main__":
    main()
