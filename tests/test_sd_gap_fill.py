"""SD proposals that fill the traced lanes' gaps (``[model] sd_gap_fill_m``): the cover distance is the ground
distance to the traced lanes' segments, a covered proposal frees its slot, and the model applies it to the SD slots
only."""

import numpy as np
import pytest
import torch

from smartmodel.config import get_config
from smartmodel.errors import ModelConfigError
from smartmodel.model.build import build
from smartmodel.model.sd_gap_fill import covered_m, gap_fill_mask
from smartmodel.point_norm import normalise_points


def _lanes(*specs, n=11):
    """Normalised lanes [1, K, n, 3] from (x0, x1, y) straight lanes along x, in ego metres."""
    pts = [np.stack([np.linspace(x0, x1, n), np.full(n, y), np.zeros(n)], 1) for x0, x1, y in specs]
    return normalise_points(torch.tensor(np.stack(pts), dtype=torch.float32))[None]


def test_cover_distance_is_metres_to_the_nearest_traced_segment():
    traced = _lanes((-40, 40, 0.0), (-40, 40, 3.5))  # two lanes 3.5 m apart, points 8 m apart along x
    sd = _lanes((-37, 37, 0.6), (-37, 37, 1.75), (-20, 20, -9.0))  # 0.6 m off, between the two, 9 m off
    c = covered_m(sd, traced, torch.ones(1, 2, dtype=torch.bool))[0]
    # the distance is to the segment (points between the traced lane's own points count), not to its 11 points
    np.testing.assert_allclose(c.numpy(), [0.6, 1.75, 9.0], atol=0.02)
    none = covered_m(sd, traced, torch.zeros(1, 2, dtype=torch.bool))[0]
    assert torch.isinf(none).all()  # no traced lane in the frame: nothing is covered
    mask = gap_fill_mask(torch.tensor([[True, True, False]]), c[None], 1.5)
    assert mask.tolist() == [[False, True, False]]  # the covered one leaves; an empty slot stays empty


def test_the_model_frees_only_covered_sd_slots(monkeypatch):
    import smartmodel.model.smart as smart

    from .test_model import MICRO, synthetic_batch

    cfg = get_config(
        "smart_tiny", **MICRO, modality="both", dense_aux=True, sat_proposals=2, num_proposals=8, sd_gap_fill_m=1.5
    )
    model = build(cfg)[0].eval()
    n_sd = model.decoder.num_sd
    traced = {
        "proposals": _lanes((-40, 40, 0.0), (-40, 40, 3.5)).repeat(2, 1, 1, 1),
        "proposal_mask": torch.ones(2, 2, dtype=torch.bool),
        "proposal_conf": torch.ones(2, 2),
        "proposal_topology": torch.zeros(2, 2, 2),
    }
    monkeypatch.setattr(smart, "traced_proposals", lambda *a, **kw: traced)
    batch = synthetic_batch(cfg=cfg)
    batch["proposals"][:, :n_sd] = _lanes(*[(-30, 30, 20.0)] * n_sd)  # every SD proposal 16.5 m from the lanes
    batch["proposals"][:, 0] = _lanes((-30, 30, 0.4))[0, 0]  # except the first: on a traced lane
    batch["proposal_mask"][:, :n_sd] = True
    seen = []
    real = model.decoder.forward
    monkeypatch.setattr(model.decoder, "forward", lambda *a: seen.append(a[4]) or real(*a))
    with torch.no_grad():
        model(batch)
    mask = seen[0]
    assert mask.shape == (2, n_sd + 2)
    assert not mask[:, 0].any() and mask[:, 1:].all()  # the covered SD slot is freed; traced slots stay
    off_cfg = get_config("smart_tiny", **MICRO, modality="both", dense_aux=True, sat_proposals=2, num_proposals=8)
    off = build(off_cfg)[0].eval()
    real_off = off.decoder.forward
    monkeypatch.setattr(off.decoder, "forward", lambda *a: seen.append(a[4]) or real_off(*a))
    with torch.no_grad():
        off(batch)
    assert seen[-1][:, 0].all()  # off (the default): every SD proposal keeps its slot


def test_gap_fill_needs_both_sources():
    for bad in ({"modality": "sat"}, {"sat_proposals": 0}, {"num_proposals": 0}, {"sd_gap_fill_m": -1.0}):
        kw = {"modality": "both", "dense_aux": True, "sat_proposals": 4, "sd_gap_fill_m": 1.5} | bad
        with pytest.raises(ModelConfigError, match="sd_gap_fill_m"):
            get_config("smart_tiny", **kw)
    assert get_config("smart_small").sd_gap_fill_m == 0.0
