"""Predicted lanes moved onto the dense fields (``model.field_refine``): on fields rasterised from a lane, a copy of
it that lies beside it or stops short comes back within a few decimetres; a lane where no field is stays put, and
an end next to the crop's border is not pulled past it."""

import numpy as np
import torch

from smartdata.geometry.region import DEFAULT_REGION
from smartmodel.dense_targets import rasterise_lanes
from smartmodel.evaluation.frechet import frechet_pair
from smartmodel.model.field_refine import refine_lanes
from smartmodel.point_norm import denormalise_points, normalise_points

H, W = 62, 31


def _lane(a, b, n=11):
    return np.stack([np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n), np.zeros(n)], axis=1)


def _fields_of(lanes_m: np.ndarray) -> dict:
    t = rasterise_lanes(lanes_m, H, W)
    logit = lambda v: torch.logit(torch.from_numpy(v).clamp(1e-4, 1 - 1e-4))  # noqa: E731
    return {
        "heat": logit(t["heat"])[None, None],
        "direction": torch.from_numpy(t["direction"])[None],
        "offset": torch.from_numpy(t["offset"])[None],
        "ends": logit(t["ends"])[None, None],
    }


def _refined(candidates: np.ndarray, dense: dict) -> np.ndarray:
    p = normalise_points(torch.from_numpy(candidates).float())[None]
    return denormalise_points(refine_lanes(p, dense))[0].numpy().astype(np.float64)


def test_lanes_beside_or_short_of_the_field_come_back_onto_it():
    truth = _lane((-30, 3.0), (20, -4.0))  # diagonal, both ends inside the crop
    dense = _fields_of(truth[None])
    candidates = np.stack(
        [
            truth + [0.0, 0.8, 0.0],  # 0.8 m to the side
            _lane((-28.8, 2.8), (18.8, -3.8)),  # 1.2 m short at both ends
            truth * [0.97, 1.0, 1.0],  # stretched
        ]
    )
    for before, after in zip(candidates, _refined(candidates, dense)):
        assert frechet_pair(truth, before) > 0.75
        assert frechet_pair(truth, after) < 0.25
        steps = np.linalg.norm(np.diff(after[:, :2], axis=0), axis=1)
        assert np.allclose(steps, steps.mean(), rtol=0.05)  # resampled evenly


def test_lanes_away_from_the_fields_stay_and_ends_do_not_leave_the_crop():
    truth = _lane((-30, -1.75), (DEFAULT_REGION.x_max_m, -1.75))  # runs out of the front of the crop
    dense = _fields_of(truth[None])
    far = _lane((-30, 15.0), (20, 15.0))
    out = _refined(np.stack([far, truth]), dense)
    np.testing.assert_allclose(out[0], far, atol=1e-4)
    assert out[1][:, 0].max() <= DEFAULT_REGION.x_max_m + 1e-3
    assert frechet_pair(truth, out[1]) < 0.3


def test_the_model_refines_only_at_prediction_and_the_setting_needs_the_dense_heads():
    import pytest

    from smartmodel.config import get_config
    from smartmodel.errors import ModelConfigError
    from smartmodel.model.smart import SMART

    with pytest.raises(ModelConfigError, match="field_refine"):
        get_config("smart_tiny", field_refine=True)
    torch.manual_seed(0)
    kw = dict(modality="sat", dense_aux=True, image_h=100, image_w=50)
    plain, refined = SMART(get_config("smart_tiny", **kw)), SMART(get_config("smart_tiny", **kw, field_refine=True))
    refined.load_state_dict(plain.state_dict())
    batch = {"image": torch.rand(2, 3, 100, 50)}
    plain.eval(), refined.eval()
    with torch.no_grad():
        a, b = plain(batch), refined(batch)
        dense = plain.dense_heads(plain._encode(batch)[2], plain.cfg.dense_hw)
        assert torch.allclose(b["pred_points"], refine_lanes(a["pred_points"], dense), atol=1e-6)
    assert torch.equal(a["pred_logits"], b["pred_logits"])
    plain.train(), refined.train()
    torch.manual_seed(1)
    a = plain(batch)
    torch.manual_seed(1)
    b = refined(batch)
    assert torch.equal(a["pred_points"], b["pred_points"])  # training reads the decoder's own lanes
