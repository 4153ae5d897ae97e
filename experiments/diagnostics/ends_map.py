"""How well a run's ends map places the inner lane ends (junction borders): for every GT lane end more than 3.5 m
inside the crop, on the first 96 val frames, the ends map sampled along the GT lane's end tangent over ±3 m; the
share of ends whose peak reaches 0.4, how far that peak lies from the true end, and the offset map's length at the
true end. A satellite run with dense heads (``dense_aux``).

    python -m experiments.diagnostics.ends_map out/heldout/run_sat_s0 out/heldout/tune11/ds
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from smartdata.geometry.region import DEFAULT_REGION as R
from smartmodel.data.batch_stream import inference_loader
from smartmodel.inference.model_outputs import target_lane_sets
from smartmodel.train.checkpoint import checkpoint_path, load_model

INSIDE_M = 3.5  # ends nearer the crop's border than this are left out
PEAK = 0.4  # an ends-field peak at least this high counts as found
PROBE_M = np.arange(-3, 3.001, 0.05)  # along the end tangent, metres from the GT end


def sample_at(field: torch.Tensor, points_m: np.ndarray) -> np.ndarray:
    """A dense field [1, C, H, W] on the ego region (row 0 at the front, column 0 on the left) sampled bilinearly at
    ego points [K, 2] → [K, C]."""
    p = torch.from_numpy(points_m).float()
    u = (R.y_max_m - p[:, 1]) / R.width_m * 2 - 1  # along the columns
    v = (R.x_max_m - p[:, 0]) / R.length_m * 2 - 1  # along the rows
    grid = torch.stack([u, v], dim=-1).view(1, -1, 1, 2)
    s = F.grid_sample(field.float(), grid, mode="bilinear", padding_mode="border", align_corners=False)
    return s[0, :, :, 0].T.numpy()


def end_probes(run: Path, data: Path, frames: int):
    """Per inner GT lane end: (the ends map's probability along its tangent [len(PROBE_M)], |offset| at the end)."""
    model, mcfg, _ = load_model(checkpoint_path(run), torch.device("cpu"))
    if not (mcfg.dense_aux and mcfg.modality != "sd"):
        raise SystemExit(f"{run}: no dense heads on the image (dense_aux = false or SD only)")
    model.eval()
    loader, _ = inference_loader(data, "val", None, mcfg, batch_size=8, workers=0, limit=frames)
    with torch.no_grad():
        for batch in loader:
            _, _, dense_in = model._encode(batch)
            dense = model.dense_heads(dense_in, mcfg.dense_hw)
            gts = target_lane_sets(batch)
            for i, fid in enumerate(batch["frame_ids"]):
                ends, offset = dense["ends"][i : i + 1], dense["offset"][i : i + 1]
                for lane in np.asarray(gts[fid].points)[..., :2]:
                    for end, inner in ((0, 1), (-1, -2)):
                        e = lane[end]
                        if min(R.x_max_m - abs(e[0]), R.y_max_m - abs(e[1])) < INSIDE_M:
                            continue
                        t = (e - lane[inner]) / (np.linalg.norm(e - lane[inner]) + 1e-9)
                        along = 1 / (1 + np.exp(-sample_at(ends, e[None] + PROBE_M[:, None] * t[None])[:, 0]))
                        yield along, float(np.linalg.norm(sample_at(offset, e[None])[0]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("data", type=Path)
    ap.add_argument("--frames", type=int, default=96)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    errs, peaks, offsets = [], [], []
    for along, offset_m in end_probes(args.run, args.data, args.frames):
        k = along.argmax()
        errs.append(PROBE_M[k])
        peaks.append(along[k])
        offsets.append(offset_m)
    errs, peaks, offsets = map(np.array, (errs, peaks, offsets))
    found = peaks >= PEAK
    print(args.run, "inner GT ends", len(errs), f"peak ≥{PEAK}:", found.mean().round(3))
    if found.any():
        e = abs(errs[found])
        print(
            f" |peak − true end| along lane: median {np.median(e):.2f} p75 {np.percentile(e, 75):.2f} "
            f"share ≤0.5 m {(e <= 0.5).mean():.3f} mean signed {errs[found].mean():.2f}"
        )
    print(f" offset map norm at GT end (should be 0): median {np.median(offsets):.2f}")


if __name__ == "__main__":
    main()
