"""Lane ends carried onto the crop's border (``model.border_snap``): GT lanes are clipped at the region's edge, so a
predicted lane that stops just short of it, heading out, is moved onto it; nothing else changes."""

import numpy as np
import pytest
import torch

from smartdata.geometry.region import DEFAULT_REGION
from smartmodel.config import get_config
from smartmodel.data.point_norm import normalise_points
from smartmodel.errors import ModelConfigError
from smartmodel.evaluation.frechet import frechet_pair
from smartmodel.inference.predict_config import PredictConfig
from smartmodel.model.postprocess.border_snap import snap_ends_to_border
from smartmodel.model.postprocess.predictions import to_predictions

X_MAX, Y_MAX = DEFAULT_REGION.x_max_m, DEFAULT_REGION.y_max_m  # 50 m, 25 m


def _lane(a, b, n=11):
    return np.stack([np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n), np.zeros(n)], axis=1)


def test_ends_short_of_the_border_reach_it_and_the_lane_is_resampled_evenly():
    truth = _lane((-20, -1.75), (X_MAX, -1.75))  # runs out of the front of the crop
    short = _lane((-20, -1.75), (X_MAX - 0.8, -1.75))  # as a traced lane stops, half a cell inside
    assert frechet_pair(truth, short) > 0.7
    snapped = snap_ends_to_border(short[None], reach_m=1.5)[0]
    assert frechet_pair(truth, snapped) < 1e-6 and snapped[-1, 0] == pytest.approx(X_MAX)
    steps = np.linalg.norm(np.diff(snapped[:, :2], axis=0), axis=1)
    assert np.allclose(steps, steps[0])
    # a start just inside the left border, running right (into the crop), moves back onto it
    entering = _lane((10, Y_MAX - 1.0), (10, -10))
    moved = snap_ends_to_border(entering[None], reach_m=1.5)[0]
    assert moved[0, 1] == pytest.approx(Y_MAX) and moved[-1, 1] == pytest.approx(-10)
    # a diagonal lane reaches the border along its own heading
    diag = _lane((30, 0), (X_MAX - 0.6, 0.6 * 2))  # heading (20 − 0.6, 1.2) / |…|
    tip = snap_ends_to_border(diag[None], reach_m=1.5)[0, -1]
    assert tip[0] == pytest.approx(X_MAX) and tip[1] == pytest.approx(1.2 + 0.6 * 1.2 / 19.4, abs=1e-6)


def test_lanes_that_end_away_from_the_border_or_run_along_it_are_unchanged():
    lanes = np.stack(
        [
            _lane((-20, 0), (X_MAX - 3.0, 0)),  # 3 m short: beyond the 1.5 m reach
            _lane((-20, Y_MAX - 0.5), (40, Y_MAX - 0.5)),  # along the left border, 0.5 m inside it
            _lane((X_MAX - 0.5, 5), (10, 5)),  # starts 0.5 m inside the front border, runs back into the crop
        ]
    )
    out = snap_ends_to_border(lanes, reach_m=1.5)
    assert np.array_equal(out[:2], lanes[:2])
    assert out[2, 0, 0] == pytest.approx(X_MAX) and out[2, -1, 0] == pytest.approx(10)  # its start only
    assert np.array_equal(snap_ends_to_border(lanes, reach_m=0.0), lanes)
    assert snap_ends_to_border(np.zeros((0, 11, 3), np.float32), 1.5).shape == (0, 11, 3)
    assert snap_ends_to_border(lanes.astype(np.float32), 1.5).dtype == np.float32


def test_predictions_snap_only_when_asked_and_the_setting_is_checked():
    lane = _lane((-20, -1.75), (X_MAX - 0.8, -1.75))
    outputs = {
        "pred_logits": torch.tensor([[2.0]]),
        "pred_points": normalise_points(torch.tensor(lane[None, None], dtype=torch.float32)),
        "pred_topology": torch.zeros(1, 1, 1),
    }
    plain = to_predictions(outputs, ["f"])["f"]["lane_centerline"][0]["points"]
    snapped = to_predictions(outputs, ["f"], border_snap_m=1.5)["f"]["lane_centerline"][0]["points"]
    assert plain[-1][0] == pytest.approx(X_MAX - 0.8, abs=1e-3) and snapped[-1][0] == pytest.approx(X_MAX, abs=1e-3)
    assert PredictConfig().border_snap_m == 1.5  # on by default: [predict] in the run
    with pytest.raises(ModelConfigError, match="border_snap_m"):
        PredictConfig(border_snap_m=-1.0)
    with pytest.raises(ModelConfigError, match="moved to \\[predict\\]"):
        get_config("smart_tiny", border_snap_m=1.5)
