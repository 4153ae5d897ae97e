"""How well a run's ends field places the inner lane ends (junction borders): for every GT lane end more than 3.5 m
inside the crop, on the first 96 val frames, the ends field sampled along the GT lane's end tangent over ±3 m; the
share of ends whose peak reaches 0.4, how far that peak lies from the true end, and the offset field's length at the
true end.

    python experiments/ends_field.py out/osm11/run_sat_axis_s1 out/osm11/ds
"""

# ruff: noqa: E501
import sys
from pathlib import Path

import numpy as np
import torch
from smartmodel.model.field_sampling import sample_fields

from smartdata.geometry.region import DEFAULT_REGION as R
from smartmodel.data.batch_stream import inference_loader
from smartmodel.inference.model_outputs import target_lane_sets
from smartmodel.train.checkpoint import checkpoint_path, load_model

run, data = Path(sys.argv[1]), Path(sys.argv[2])
model, mcfg, _ = load_model(checkpoint_path(run), torch.device("cpu"))
model.eval()
loader, _ = inference_loader(data, "val", None, mcfg, batch_size=8, workers=0, limit=96)
errs, peaks, lat_off = [], [], []
s = torch.arange(-3, 3.001, 0.05)
with torch.no_grad():
    for batch in loader:
        _, _, dense_in = model._encode(batch)
        dense = model.dense_heads(dense_in, mcfg.dense_hw)
        gts = target_lane_sets(batch)
        for i, fid in enumerate(batch["frame_ids"]):
            G = np.asarray(gts[fid].points)[..., :2]
            d1 = {k: v[i : i + 1] for k, v in dense.items()}
            for g in G:
                for gi, gn in ((0, 1), (-1, -2)):
                    e = g[gi]
                    t = e - g[gn]
                    t = t / (np.linalg.norm(t) + 1e-9)
                    if min(R.x_max_m - abs(e[0]), R.y_max_m - abs(e[1])) < 3.5:
                        continue
                    probe = torch.from_numpy(e[None] + s.numpy()[:, None] * t[None]).float()[None]
                    f = sample_fields(probe, d1, only=("ends", "offset"))
                    v = f["ends"][0].sigmoid().numpy()
                    k = v.argmax()
                    errs.append(s[k].item())
                    peaks.append(v[k])
                    # lateral accuracy of the offset field at the GT end
                    off = sample_fields(torch.from_numpy(e[None, None]).float(), d1, only=("offset",))["offset"][
                        0, 0
                    ].numpy()
                    lat_off.append(np.linalg.norm(off))
errs, peaks, lat_off = map(np.array, (errs, peaks, lat_off))
print(run, "inner GT ends", len(errs), "peak ≥0.4:", (peaks >= 0.4).mean().round(3))
m = peaks >= 0.4
print(
    " |peak − true end| along lane: median",
    np.median(abs(errs[m])).round(2),
    "p75",
    np.percentile(abs(errs[m]), 75).round(2),
    "share ≤0.5 m",
    (abs(errs[m]) <= 0.5).mean().round(3),
    "mean signed",
    errs[m].mean().round(2),
)
print(" offset field norm at GT end (should be 0): median", np.median(lat_off).round(2))
