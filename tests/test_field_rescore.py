"""Lane scores checked against the dense fields (``model.field_rescore``): on fields rasterised from a lane, the lane
itself scores near 1, the same lane 2 m to the side or traced backwards scores less or nothing, and the weight moves
the score between the decoder's own and the fields' quality."""

import numpy as np
import pytest
import torch

from smartmodel.config import get_config
from smartmodel.dense_targets import rasterise_lanes
from smartmodel.errors import ModelConfigError
from smartmodel.model.field_rescore import field_quality, rescored_logits
from smartmodel.model.smart import SMART
from smartmodel.point_norm import normalise_points

H, W = 62, 31  # smart_small's stride-4 grid


def _lane(a, b, n=11):
    return np.stack([np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n), np.zeros(n)], axis=1)


def _fields_of(lanes_m: np.ndarray) -> dict:
    """Raw head outputs that are exactly the rasterised targets (heat as logits)."""
    t = rasterise_lanes(lanes_m, H, W)
    heat = torch.from_numpy(t["heat"]).clamp(1e-4, 1 - 1e-4)
    return {
        "heat": torch.logit(heat)[None, None],
        "direction": torch.from_numpy(t["direction"])[None],
        "offset": torch.from_numpy(t["offset"])[None],
        "ends": torch.zeros(1, 1, H, W),
    }


def test_a_lane_on_the_field_scores_high_and_one_beside_or_backwards_scores_low():
    truth = _lane((-40, -1.75), (40, -1.75))
    dense = _fields_of(truth[None])
    candidates = np.stack(
        [
            truth,
            truth + [0.0, 0.5, 0.0],  # half a metre to the side
            truth + [0.0, 2.0, 0.0],  # two metres to the side
            truth[::-1].copy(),  # the right place, the wrong way round
            _lane((-40, 15.0), (40, 15.0)),  # where no lane is
        ]
    )
    q = field_quality(normalise_points(torch.from_numpy(candidates).float())[None], dense)[0].numpy()
    assert q[0] > 0.8  # interior points read 0 m; the two end points ≈ 0.3 m (cells past the end point back to it)
    assert q[0] > q[1] > q[2] and q[1] == pytest.approx(np.exp(-0.5 / 2), abs=0.08)
    assert q[2] < 0.45 and q[3] == 0.0 and q[4] < 0.1


def test_the_weight_moves_the_score_from_the_decoders_to_the_fields():
    logits, quality = torch.tensor([[1.0, -2.0]]), torch.tensor([[0.2, 0.9]])
    assert torch.allclose(rescored_logits(logits, quality, 0.0), logits, atol=1e-5)
    assert torch.allclose(rescored_logits(logits, quality, 1.0).sigmoid(), quality, atol=1e-5)
    half = rescored_logits(logits, quality, 0.5).sigmoid()
    assert torch.allclose(half, (logits.sigmoid() * quality).sqrt(), atol=1e-5)
    with pytest.raises(ValueError, match="field_rescore"):
        rescored_logits(logits, quality, 1.5)


def test_the_setting_needs_the_dense_heads_and_only_changes_scores_at_prediction():
    assert get_config("smart_small").field_rescore == 0.0
    with pytest.raises(ModelConfigError, match="dense_aux"):
        get_config("smart_tiny", field_rescore=0.5)
    with pytest.raises(ModelConfigError, match="field_rescore"):
        get_config("smart_tiny", dense_aux=True, field_rescore=2.0)
    torch.manual_seed(0)
    kw = dict(modality="sat", dense_aux=True, image_h=100, image_w=50)
    plain = SMART(get_config("smart_tiny", **kw))
    rescored = SMART(get_config("smart_tiny", **kw, field_rescore=1.0))
    rescored.load_state_dict(plain.state_dict())
    batch = {"image": torch.rand(2, 3, 100, 50)}
    plain.eval(), rescored.eval()
    with torch.no_grad():
        a, b = plain(batch), rescored(batch)
    assert torch.equal(a["pred_points"], b["pred_points"])
    dense = plain.dense_heads(plain._encode(batch)[2], plain.cfg.dense_hw)
    assert torch.allclose(
        b["pred_logits"].sigmoid(), field_quality(a["pred_points"], dense).clamp(1e-6, 1 - 1e-6), atol=1e-5
    )
    plain.train(), rescored.train()
    torch.manual_seed(1)
    a = plain(batch)
    torch.manual_seed(1)
    b = rescored(batch)
    assert torch.equal(a["pred_logits"], b["pred_logits"])  # training reads the head's own scores
