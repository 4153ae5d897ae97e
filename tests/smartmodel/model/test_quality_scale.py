"""``[model] quality_scale_m``: a matched lane's score target exp(−d / s) follows the configured scale, reaches the
criterion from the config, and a scale that is not positive is refused with the field's name."""

import math

import pytest
import torch

from smartmodel.config import get_config
from smartmodel.data.point_norm import denormalise_points, normalise_points
from smartmodel.errors import ModelConfigError
from smartmodel.model.build import build
from smartmodel.model.criterion import match_quality


def _lane_pair(offset_m: float) -> tuple[torch.Tensor, torch.Tensor]:
    gt_m = torch.stack([torch.linspace(-40.0, 40.0, 11), torch.zeros(11), torch.zeros(11)], dim=-1)[None]
    pred_m = gt_m.clone()
    pred_m[0, 5, 1] += offset_m  # one point off sideways: the largest point distance is offset_m
    return normalise_points(pred_m), normalise_points(gt_m)


@pytest.mark.parametrize("scale_m", [1.0, 2.0])
def test_quality_is_exp_of_the_largest_point_distance_over_the_scale(scale_m):
    pred, gt = _lane_pair(1.5)
    d = (denormalise_points(pred) - denormalise_points(gt)).norm(dim=-1).amax().item()
    assert d == pytest.approx(1.5, abs=1e-3)
    assert match_quality(pred, gt, scale_m).item() == pytest.approx(math.exp(-1.5 / scale_m), rel=1e-3)


def test_a_sharper_scale_separates_lanes_inside_and_outside_one_metre_more():
    near, far = _lane_pair(0.5), _lane_pair(1.5)
    ratio = {s: (match_quality(*near, s) / match_quality(*far, s)).item() for s in (1.0, 2.0)}
    assert ratio[1.0] == pytest.approx(math.e, rel=1e-3)
    assert ratio[2.0] == pytest.approx(math.exp(0.5), rel=1e-3)


def test_the_config_field_reaches_the_criterion_and_bad_values_are_refused():
    _, criterion, _ = build(get_config("smart_tiny", quality_scale_m=1.0))
    assert criterion.quality_scale_m == 1.0
    assert build(get_config("smart_tiny"))[1].quality_scale_m == 2.0
    for bad in (0.0, -1.0):
        with pytest.raises(ModelConfigError, match="quality_scale_m"):
            get_config("smart_tiny", quality_scale_m=bad)
