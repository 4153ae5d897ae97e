"""The shipped recipe: which pieces each modality gets in every named configuration, the [predict] section stored
with the model, and checkpoints trained before either (they load with their own settings, or are refused)."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import asdict, fields

import pytest
import torch

from smartmodel.config import (
    MODALITY_RECIPE,
    REGISTRY,
    REMOVED_SETTINGS,
    ModelConfig,
    config_from_checkpoint,
    get_config,
)
from smartmodel.errors import ModelConfigError
from smartmodel.inference.predict_config import PredictConfig, predict_config_of
from smartmodel.model.build import build
from smartmodel.train.checkpoint import load_run, save_checkpoint
from smartmodel.train.train_config import TrainConfig, load_train_config

SAT_PIECES = dict(
    dense_aux=True, sat_proposals=48, trace_axis=True, register_imagery=True, score_loss_gain=4.0, w_dense=2.0
)
TINY = dict(d_model=32, n_heads=4, bev_h=20, bev_w=10, num_queries=12, image_h=64, image_w=32, ffn_dim=64)


@pytest.mark.parametrize("name", ["smart_tiny", "smart_small", "smart_paper"])
def test_every_shipped_configuration_carries_the_measured_pieces_of_its_modality(name):
    for modality in ("sat", "both"):
        cfg = get_config(name, modality=modality)
        assert {k: getattr(cfg, k) for k in SAT_PIECES} == SAT_PIECES, (name, modality)
    # the point loss x 2 for SD + satellite only (satellite only was level with it: rows both_pts2 / sat_pts2)
    assert get_config(name, modality="both").w_pts == 10.0 and get_config(name, modality="sat").w_pts == 5.0
    sd = get_config(name, modality="sd")
    assert not sd.dense_aux and sd.sat_proposals == 0 and sd.score_loss_gain == 1.0 and not sd.register_imagery
    assert sd.w_dense == 1.0 and sd.w_pts == 5.0  # no dense heads; the point loss as it was measured
    for modality in ("sat", "both", "sd"):  # the SD field and SD proposals in every recipe configuration
        cfg = get_config(name, modality=modality)
        assert cfg.sd_field and cfg.num_proposals > 0 and cfg.decoder_sat_levels == 2


def test_the_papers_model_as_published_stays_a_named_variant():
    plain, paper = get_config("smart_paper_plain", modality="sat"), get_config("smart_paper", modality="sat")
    assert not plain.dense_aux and plain.sat_proposals == 0 and not plain.sd_field and plain.num_proposals == 0
    same = ("backbone", "d_model", "bev_h", "bev_w", "num_queries", "decoder_layers", "sd_layers", "image_h")
    assert all(getattr(plain, k) == getattr(paper, k) for k in same)


def test_overrides_switch_a_piece_off_after_the_recipe():
    cfg = get_config("smart_small", modality="sat", dense_aux=False, sat_proposals=0)
    assert not cfg.dense_aux and cfg.sat_proposals == 0 and cfg.trace_axis  # the rest of the recipe stays
    assert set(MODALITY_RECIPE) == {"sat", "both", "sd"}


def test_removed_switches_are_gone_and_say_where_to_look():
    names = {f.name for f in fields(ModelConfig)}
    assert not names & set(REMOVED_SETTINGS)
    assert not names & {"junction_connectors", "border_snap_m"}  # moved to [predict]
    for key in ("field_refine", "o2m_queries", "junction_connectors"):
        with pytest.raises(ModelConfigError, match="docs/experiments.md"):
            get_config("smart_tiny", **{key: 1})


def _legacy_model_config(**changes) -> dict:
    """A model_config as checkpoints stored it before the recipe: every field, the removed ones included."""
    d = asdict(get_config("smart_tiny", **TINY))
    d.update(
        o2m_queries=0, o2m_repeats=3, w_o2m=1.0, sd_gap_fill_m=0.0, sat_connectors=False, field_refine=False,
        field_rescore=0.0, dense_stride=4, junction_connectors=False, border_snap_m=0.0,
    )  # fmt: skip
    d.update(changes)
    return d


def test_a_checkpoint_from_before_the_recipe_loads_with_its_own_settings(tmp_path):
    old = _legacy_model_config(junction_connectors=True, border_snap_m=1.0, dense_aux=False, sat_proposals=0)
    cfg = config_from_checkpoint(old)
    assert not cfg.dense_aux and cfg.sat_proposals == 0  # what it was trained as, not today's recipe
    model = build(cfg)[0]
    state = {"model": model.state_dict(), "model_config": old, "step": 3, "train_config": {"lr": 1e-3}}
    torch.save(state, tmp_path / "old.pt")
    run = load_run(tmp_path / "old.pt")
    assert run.predict == PredictConfig(junction_connectors=True, border_snap_m=1.0)
    plain = predict_config_of({"model_config": _legacy_model_config()})
    assert plain == PredictConfig(junction_connectors=False, border_snap_m=0.0)  # predictions stay what they were


def test_a_checkpoint_that_used_a_removed_switch_is_refused_in_one_line():
    with pytest.raises(ModelConfigError, match="field_refine = True") as exc:
        config_from_checkpoint(_legacy_model_config(field_refine=True))
    assert "\n" not in str(exc.value) and "retrain" in str(exc.value)


def test_the_predict_section_is_read_checked_and_stored_in_the_checkpoint(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('[model]\nconfig = "smart_tiny"\n[predict]\nborder_snap_m = 2\ntopology_threshold = 0.3\n')
    tcfg = load_train_config(p)
    assert tcfg.predict == PredictConfig(border_snap_m=2.0, topology_threshold=0.3)
    assert load_train_config(p, max_steps=5).predict == tcfg.predict  # CLI overrides keep the section
    for bad, key in (("colour = 1", "colour"), ("border_snap_m = -1", "border_snap_m"),
                     ('topology_threshold = "auto"', "topology_threshold"), ("batch_size = 0", "batch_size"),
                     ('junction_connectors = "yes"', "junction_connectors")):  # fmt: skip
        p.write_text(f"[predict]\n{bad}\n")
        with pytest.raises(ModelConfigError, match=key) as exc:
            load_train_config(p)
        assert str(p) in str(exc.value)
    mcfg = get_config("smart_tiny", **TINY)
    model = build(mcfg)[0]
    opt = torch.optim.SGD(model.parameters(), lr=0.1)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 1.0)
    scaler = torch.amp.GradScaler("cpu", enabled=False)
    ckpt = tmp_path / "new.pt"
    save_checkpoint(ckpt, model=model, opt=opt, sched=sched, scaler=scaler, step=1, mcfg=mcfg, tcfg=tcfg)
    assert load_run(ckpt).predict == tcfg.predict
    assert load_run(ckpt).config == mcfg


def test_defaults_of_the_predict_section_are_the_measured_ones():
    d = PredictConfig()
    assert d.junction_connectors and d.border_snap_m == 1.5 and d.topology_threshold == "calibration"
    assert TrainConfig().predict == d and TrainConfig().tensorboard


def test_smart_predict_lists_no_switch_that_was_measured_worse():
    r = subprocess.run(
        [sys.executable, "-m", "smartmodel.cli", "predict", "--help"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    for gone in ("--field-refine", "--field-rescore", "--sat-connectors", "--o2m"):
        assert gone not in r.stdout
    assert "--no-junction-connectors" in r.stdout and "--border-snap-m" in r.stdout


def test_registry_names():
    assert set(REGISTRY) == {"smart_tiny", "smart_small", "smart_paper", "smart_paper_plain"}


def test_metrics_records_become_tensorboard_scalars():
    from smartmodel.train.tensorboard_log import scalars

    rec = {"step": 3, "loss": 1.5, "lr": 1e-3, "val": {"DET_l": 0.2, "DET_l_per_threshold": {"1.0": 0.1}}, "x": "s"}
    assert scalars(rec) == [
        ("train/loss", 1.5),
        ("train/lr", 1e-3),
        ("val/DET_l", 0.2),
        ("val/DET_l_per_threshold/1.0", 0.1),
    ]
