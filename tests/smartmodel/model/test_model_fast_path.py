"""The inference path of the model against its slow path (``model.slow_path.use_slow_path``)."""

import pytest
import torch

import smartmodel.model.bev_fusion as bev_fusion
from smartmodel.config import get_config
from smartmodel.model.build import build
from smartmodel.model.deformable_attention import MSDeformAttn
from smartmodel.model.heads import TopologyHead
from smartmodel.model.slow_path import use_slow_path
from tests.smartmodel.model.test_model import MICRO, synthetic_batch


def perturbed_model(**overrides):
    """Random weights everywhere: the initialisation zeroes offsets, attention weights and the point head, which
    would hide differences in the sampling."""
    torch.manual_seed(0)
    cfg = get_config("smart_tiny", **{**MICRO, **overrides})
    model, _, post = build(cfg)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if "norm" not in name and "bn" not in name and "downsample.1" not in name:
                p.add_(torch.randn_like(p) * 0.05)
    return cfg, model.eval(), post


def compare(model, batch):
    outs = {}
    with torch.inference_mode():
        for slow in (True, False):
            use_slow_path(model, slow)
            outs[slow] = model(batch)
    return outs[True], outs[False]


@pytest.fixture()
def small_blocks(monkeypatch):
    """Blocks smaller than the micro model, so that the block loops run more than once."""
    monkeypatch.setattr(bev_fusion, "CHUNK_TOKENS", 64)
    monkeypatch.setattr(TopologyHead, "CHUNK_PAIRS", 40)


@pytest.mark.parametrize(
    "overrides",
    [dict(sd_field=False, num_proposals=0, decoder_sat_levels=0), dict(), dict(modality="sat"), dict(modality="sd")],
)
def test_fast_path_matches_the_slow_path(small_blocks, overrides):
    cfg, model, post = perturbed_model(**overrides)
    batch = synthetic_batch(3, cfg=cfg, seed=4)
    ref, fast = compare(model, batch)
    for key in ("pred_logits", "pred_points", "pred_topology", "bev"):
        torch.testing.assert_close(fast[key], ref[key], rtol=0, atol=1e-4, msg=key)
    for a, b in zip(ref["aux"], fast["aux"]):
        torch.testing.assert_close(b["pred_points"], a["pred_points"], rtol=0, atol=1e-4)
    assert post(fast, ["a", "b", "c"])["b"]["lane_centerline"]  # the channels-last BEV and outputs post-process


def test_both_deformable_orders_are_taken_and_agree():
    torch.manual_seed(1)
    attn = MSDeformAttn(32, 4, 2, 3)
    with torch.no_grad():
        for p in attn.parameters():
            p.add_(torch.randn_like(p) * 0.3)
    values = [torch.randn(2, 32, 9, 7), torch.randn(2, 32, 5, 4)]
    for q in (2, 40):  # 2 queries: fewer samples than cells (sample, then project); 40: the other order
        query, ref = torch.randn(2, q, 32), torch.rand(2, q, 3, 2) * 1.4 - 0.2  # some points outside the maps
        with torch.no_grad():
            attn.fast = False
            want = attn(query, ref, values)
            attn.fast = True
            got = attn(query, ref, values)
        torch.testing.assert_close(got, want, rtol=0, atol=1e-5)


def test_input_independent_cache_follows_the_weights():
    cfg, model, _ = perturbed_model(sd_field=False, num_proposals=0, decoder_sat_levels=0)
    batch = synthetic_batch(2, cfg=cfg)
    with torch.inference_mode():
        first = model(batch)["bev"].clone()
    state = {k: v.clone() for k, v in model.state_dict().items()}
    state["fusion.query"] += 0.5
    state["fusion.sd_attn.in_proj_weight"] *= 1.5
    model.load_state_dict(state)
    _, fresh, _ = perturbed_model(sd_field=False, num_proposals=0, decoder_sat_levels=0)
    fresh.load_state_dict(state)
    use_slow_path(fresh)
    with torch.inference_mode():
        after, want = model(batch)["bev"], fresh(batch)["bev"]
    assert (after - first).abs().max() > 1e-2  # the kept projection was recomputed
    torch.testing.assert_close(after, want, rtol=0, atol=1e-4)


def test_training_mode_keeps_the_slow_path_fusion_and_gradients():
    cfg, model, _ = perturbed_model()
    model.train()
    batch = synthetic_batch(2, cfg=cfg)
    out = model(batch)
    out["pred_topology"].sum().backward()
    assert model.fusion.query.grad is not None and torch.isfinite(model.fusion.query.grad).all()
