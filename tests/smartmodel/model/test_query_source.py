"""``out["query_source"]``: every query says where it started (a free query, an SD proposal's slot, a lane traced
in the dense maps); an empty proposal slot is a free query."""

import torch

from smartmodel.config import get_config
from smartmodel.model.build import build
from smartmodel.model.smart import QUERY_FREE, QUERY_SD, QUERY_SOURCES, QUERY_TRACED
from tests.smartmodel.model.test_model import MICRO, synthetic_batch


def _sources(**overrides) -> tuple[torch.Tensor, dict, object]:
    cfg = get_config("smart_tiny", **{**MICRO, **overrides})
    model = build(cfg)[0].eval()
    batch = synthetic_batch(cfg=cfg)
    with torch.no_grad():
        out = model(batch)
    return out["query_source"], batch, model


def test_sd_proposal_slots_are_sd_where_filled_and_free_elsewhere():
    src, batch, model = _sources(modality="sd", num_proposals=6)
    n = model.decoder.num_sd
    assert src.shape == (2, 12) and src.dtype == torch.long and n == 6
    filled = batch["proposal_mask"][:, :n]
    assert torch.equal(src[:, :n] == QUERY_SD, filled)
    assert (src[:, :n][~filled] == QUERY_FREE).all() and (src[:, n:] == QUERY_FREE).all()


def test_traced_slots_follow_the_sd_ones(monkeypatch):
    import smartmodel.model.smart as smart

    real = smart.traced_proposals

    def traced_every_other_slot(*a, **kw):  # random micro fields trace nothing: fill slots 0 and 2 of each frame
        t = real(*a, **kw)
        t["proposal_mask"] = torch.zeros_like(t["proposal_mask"])
        t["proposal_mask"][:, ::2] = True
        return t

    monkeypatch.setattr(smart, "traced_proposals", traced_every_other_slot)
    src, batch, model = _sources(modality="both", num_proposals=4, dense_aux=True, sat_proposals=4)
    n_sd, n_sat = model.decoder.num_sd, model.decoder.num_sat
    assert (n_sd, n_sat) == (4, 4)
    assert torch.equal(src[:, :n_sd] == QUERY_SD, batch["proposal_mask"][:, :n_sd])
    assert src[:, n_sd : n_sd + n_sat].tolist() == [[QUERY_TRACED, QUERY_FREE] * 2] * 2
    assert (src[:, n_sd + n_sat :] == QUERY_FREE).all()
    assert QUERY_SOURCES[QUERY_TRACED] == "traced" and QUERY_SOURCES[QUERY_SD] == "sd"


def test_a_model_without_proposals_has_only_free_queries():
    src, _, _ = _sources(modality="sat")
    assert (src == QUERY_FREE).all()
