"""``[model] score_loss_gain``: the lane-score loss alone is multiplied (points, topology and the Hungarian matching
are not), the field reaches the criterion from the config, and a gain that is not positive is refused by name."""

import pytest
import torch

from smartmodel.config import get_config
from smartmodel.errors import ModelConfigError
from smartmodel.model.build import build
from smartmodel.model.criterion import SetCriterion


def _outputs_and_targets(seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    b, q, gts = 2, 10, 3
    outputs = {
        "pred_logits": torch.randn(b, q, generator=g),
        "pred_points": torch.rand(b, q, 11, 3, generator=g),
        "pred_topology": torch.randn(b, q, q, generator=g),
    }
    targets = [
        {"points": torch.rand(gts, 11, 3, generator=g), "topology": (torch.rand(gts, gts, generator=g) > 0.5).float()}
        for _ in range(b)
    ]
    return outputs, targets


@pytest.mark.parametrize("gain", [0.5, 4.0])
def test_the_gain_multiplies_the_score_loss_and_nothing_else(gain):
    outputs, targets = _outputs_and_targets()
    weights = {"loss_cls": 2.0, "loss_pts": 5.0, "loss_topo": 1.0, "loss_dense": 1.0}
    plain = SetCriterion(weights, aux_loss=False).layer_loss(outputs, targets)
    gained = SetCriterion(weights, aux_loss=False, score_loss_gain=gain).layer_loss(outputs, targets)
    for part in ("loss_cls", "loss_pts", "loss_topo"):  # the same matching, so the same components
        assert gained[part].item() == pytest.approx(plain[part].item(), rel=1e-6)
    extra = (gain - 1.0) * 2.0 * plain["loss_cls"].item()
    assert gained["loss"].item() == pytest.approx(plain["loss"].item() + extra, rel=1e-6)
    assert plain["loss_cls"].item() > 0  # the check above is not vacuous


def test_the_config_field_reaches_the_criterion_and_bad_values_are_refused():
    assert build(get_config("smart_tiny", score_loss_gain=2.0))[1].score_loss_gain == 2.0
    assert build(get_config("smart_tiny", modality="sat"))[1].score_loss_gain == 4.0  # the satellite recipe
    assert build(get_config("smart_tiny", modality="sd"))[1].score_loss_gain == 1.0  # measured no help for SD only
    for bad in (0.0, -2.0):
        with pytest.raises(ModelConfigError, match="score_loss_gain"):
            get_config("smart_tiny", score_loss_gain=bad)


def test_the_weight_dict_names_every_weighted_component_and_no_other():
    with pytest.raises(ModelConfigError, match="loss_dense"):
        SetCriterion({"loss_cls": 2.0, "loss_pts": 5.0, "loss_topo": 1.0})
    with pytest.raises(ModelConfigError, match="loss_bbox"):
        SetCriterion({"loss_cls": 2.0, "loss_pts": 5.0, "loss_topo": 1.0, "loss_dense": 1.0, "loss_bbox": 5.0})
