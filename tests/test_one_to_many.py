"""One-to-many matching (``o2m_queries``): the extra query group is training-only and masked from the first group,
each GT lane trains ``o2m_repeats`` of its queries, and its gradient reaches its own embeddings."""

import pytest
import torch

from smartmodel.config import get_config
from smartmodel.errors import ModelConfigError
from smartmodel.model.build import build
from smartmodel.model.matcher import hungarian_match

from .test_model import MICRO, synthetic_batch


def _pair(**kw):
    """A model with the one-to-many group and one without, holding the same weights for everything they share."""
    base = dict(MICRO, dropout=0.0, **kw)
    torch.manual_seed(0)
    with_o2m, crit, _ = build(get_config("smart_tiny", o2m_queries=20, o2m_repeats=3, **base))
    plain, _, _ = build(get_config("smart_tiny", **base))
    missing, unexpected = plain.load_state_dict(with_o2m.state_dict(), strict=False)
    assert not missing and sorted(unexpected) == ["decoder.o2m_query.weight", "decoder.o2m_query_pos.weight"]
    return with_o2m, plain, crit


@pytest.mark.parametrize("modality", ["both", "sat"])
def test_the_first_group_computes_what_it_computes_alone(modality):
    with_o2m, plain, _ = _pair(modality=modality)
    batch = synthetic_batch(cfg=with_o2m.cfg)
    for train in (True, False):
        with_o2m.train(train)
        plain.train(train)
        a, b = with_o2m(batch), plain(batch)
        for key in ("pred_logits", "pred_points", "pred_topology"):
            assert torch.allclose(a[key], b[key], atol=1e-5), (train, key)
        assert ("o2m" in a) == train, "the extra group runs in training only"
    with_o2m.train()
    out = with_o2m(batch)
    assert len(out["o2m"]) == with_o2m.cfg.decoder_layers
    assert out["o2m"][-1]["pred_points"].shape == (2, 20, 11, 3) and "pred_topology" not in out["o2m"][-1]


def test_each_gt_lane_trains_k_queries_and_the_group_learns():
    with_o2m, plain, crit = _pair(modality="both")
    with_o2m.train()
    batch = synthetic_batch(cfg=with_o2m.cfg, lanes=4)
    out = with_o2m(batch)
    repeated = [t["points"].repeat(3, 1, 1) for t in batch["targets"]]
    last = out["o2m"][-1]
    for qi, gj in hungarian_match(last["pred_logits"], last["pred_points"], repeated, 2.0, 5.0):
        assert len(qi) == 12 and len(set(qi.tolist())) == 12  # 4 lanes × 3 copies, 12 distinct queries
        assert sorted((gj % 4).tolist()) == sorted([0, 1, 2, 3] * 3)
    losses = crit(out, batch["targets"])
    plain.train()
    alone = crit(plain(batch), batch["targets"])
    assert losses["loss_o2m"] > 0 and losses["loss"] > alone["loss"]
    assert torch.allclose(losses["loss_cls"], alone["loss_cls"], atol=1e-5)  # the first group's own terms unchanged
    losses["loss"].backward()
    grad = with_o2m.decoder.o2m_query.weight.grad
    assert grad is not None and grad.abs().sum() > 0
    opt = torch.optim.Adam(with_o2m.parameters(), lr=3e-3)
    first = float(losses["loss_o2m"])
    for _ in range(30):
        opt.zero_grad()
        loss = crit(with_o2m(batch), batch["targets"])
        loss["loss"].backward()
        opt.step()
    assert float(loss["loss_o2m"]) < 0.85 * first  # 1.25 → 0.99 in 30 steps


def test_bad_o2m_settings_say_what_to_change():
    with pytest.raises(ModelConfigError, match="o2m_repeats"):
        get_config("smart_tiny", o2m_queries=10, o2m_repeats=0)
    with pytest.raises(ModelConfigError, match="o2m_queries"):
        get_config("smart_tiny", o2m_queries=-1)
