"""The topology decision threshold: the logit shift in postprocess, the calibration search, the run file."""

from __future__ import annotations

import json
import math

import pytest
import torch

from smartmodel.data.point_norm import normalise_points
from smartmodel.data.samples import collate
from smartmodel.errors import DataError
from smartmodel.inference.topology_calibration import (
    CALIBRATION_FILE,
    TopologyCalibration,
    calibrate_topology_threshold,
    read_threshold,
    write_calibration,
)
from smartmodel.model.postprocess.predictions import to_predictions


def _logit(p: float) -> float:
    return math.log(p / (1 - p))


def _outputs(topology_probs: torch.Tensor, n: int) -> dict:
    pts = torch.zeros(1, n, 11, 3)
    pts[0, :, :, 0] = torch.linspace(-40, 40, 11)
    pts[0, :, :, 1] = torch.linspace(-20, 20, n)[:, None]
    return {
        "pred_logits": torch.linspace(3, 1, n)[None],
        "pred_points": normalise_points(pts),
        "pred_topology": torch.logit(topology_probs)[None],
    }


def test_threshold_maps_to_one_half_and_keeps_the_order():
    probs = torch.tensor([[0.02, 0.2, 0.3], [0.45, 0.6, 0.9], [0.1, 0.15, 0.99]])
    base = to_predictions(_outputs(probs, 3), ["f"])["f"]
    shifted = to_predictions(_outputs(probs, 3), ["f"], topology_threshold=0.2)["f"]
    i = [l["id"] for l in base["lane_centerline"]]
    assert i == [l["id"] for l in shifted["lane_centerline"]]
    b, s = torch.tensor(base["topology_lclc"]).flatten(), torch.tensor(shifted["topology_lclc"]).flatten()
    assert torch.equal(torch.argsort(b, stable=True), torch.argsort(s, stable=True))
    # 0.2 is now exactly the cut: the entry that was 0.2 reads 0.5, and the same entries lie above it
    order = torch.tensor(i)
    shifted_probs = probs[order][:, order].flatten()
    assert abs(s[int((shifted_probs - 0.2).abs().argmin())].item() - 0.5) < 1e-3
    assert torch.equal(s > 0.5, shifted_probs > 0.2)
    with pytest.raises(ValueError, match="topology_threshold"):
        to_predictions(_outputs(probs, 3), ["f"], topology_threshold=1.0)


class _FixedModel(torch.nn.Module):
    """Returns the same outputs for every frame: perfect lanes, true links scored 0.3, others 0.05."""

    def forward(self, batch):
        outs = []
        for t in batch["targets"]:
            n = t["points"].shape[0]
            logits = torch.full((n, n), _logit(0.05))
            logits[t["topology"] > 0] = _logit(0.3)
            outs.append({"pred_logits": torch.full((n,), 4.0), "pred_points": t["points"], "pred_topology": logits})
        return {k: torch.stack([o[k] for o in outs]) for k in outs[0]}


def _sample(fid: str, n: int) -> dict:
    pts = torch.zeros(n, 11, 3)
    pts[:, :, 0] = torch.linspace(0, 40, 11)
    pts[:, :, 1] = torch.arange(n)[:, None] * 4.0 - 10
    if n > 1:  # a chain: lane i continues into lane i + 1 (the geometry does not matter to TOP_ll)
        pts[1:, :, 0] -= 45
    topo = torch.zeros(n, n)
    for i in range(n - 1):
        topo[i, i + 1] = 1
    return {
        "frame_id": fid,
        "city": "sim",
        "image": torch.zeros(3, 8, 16),
        "sd_points": torch.zeros(4, 11, 2),
        "sd_attrs": torch.zeros(4, 13),
        "sd_mask": torch.zeros(4, dtype=torch.bool),
        "proposals": torch.zeros(2, 11, 3),
        "proposal_mask": torch.zeros(2, dtype=torch.bool),
        "proposal_conf": torch.zeros(2),
        "proposal_topology": torch.zeros(2, 2),
        "target": {"points": normalise_points(pts), "topology": topo},
    }


def test_calibration_finds_the_under_confident_links():
    samples = [_sample(f"f{k}", 4) for k in range(3)]
    cal = calibrate_topology_threshold(_FixedModel(), [collate(samples[:2]), collate(samples[2:])], "train")
    assert cal.split == "train" and cal.n_frames == 3
    # a link counts when its score is strictly above the cut: every threshold below 0.3 finds all links
    assert cal.top_ll_by_threshold["0.5"] == cal.top_ll_by_threshold["0.3"] < cal.top_ll_by_threshold["0.25"] == 1.0
    assert cal.threshold == 0.25  # ties go to the threshold nearest 0.5
    with pytest.raises(DataError, match="no 'train' frames"):
        calibrate_topology_threshold(_FixedModel(), [], "train")


def test_run_file_round_trip_and_bad_file(tmp_path):
    from smartmodel.train.checkpoint import file_digest

    (tmp_path / "last.pt").write_bytes(b"weights")
    assert read_threshold(tmp_path) == 0.5
    write_calibration(
        tmp_path, TopologyCalibration(0.15, "train", 10, {"0.5": 0.1, "0.15": 0.2}, file_digest(tmp_path))
    )
    assert read_threshold(tmp_path) == 0.15
    assert read_threshold(tmp_path / "last.pt") == 0.15
    (tmp_path / "last.pt").write_bytes(b"other weights")  # trained further: the calibration no longer applies
    with pytest.raises(DataError, match="another checkpoint"):
        read_threshold(tmp_path)
    (tmp_path / CALIBRATION_FILE).write_text(json.dumps({"threshold": 7}))
    with pytest.raises(DataError, match=CALIBRATION_FILE):
        read_threshold(tmp_path)
    (tmp_path / CALIBRATION_FILE).write_text("{")
    with pytest.raises(DataError, match="not a topology calibration"):
        read_threshold(tmp_path)
