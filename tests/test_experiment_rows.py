"""The experiment rows (experiments/rows/*.toml): every row validates, an unknown or removed key is refused naming the
row file and the key, and a row's generated pipeline is what `smart train` reads."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.rows import RowError, all_row_paths, load_row, row_path
from experiments.run import main as run_main
from smartmodel.config import get_config
from smartmodel.train.train_config import load_train_config


def write_row(folder: Path, name: str, body: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\nmodality = "sat"\ndescription = "a test row"\n{body}')
    return path


def test_every_row_file_validates():
    paths = all_row_paths()
    assert {"sd", "sat", "both"} <= {p.stem for p in paths}  # the held-out defaults
    for path in paths:
        row = load_row(path)
        assert row.name == path.stem and row.description


def test_the_defaults_rows_override_nothing():
    for name in ("sd", "sat", "both"):
        row = load_row(row_path(name))
        assert (row.model, row.train, row.predict) == ({}, {}, {})


@pytest.mark.parametrize(
    "body, key, hint",
    [
        ("[model]\nnot_a_setting = 1\n", "not_a_setting", "ModelConfig"),
        ("[model]\no2m_queries = 8\n", "o2m_queries", "removed after measurement"),
        ("[model]\njunction_connectors = true\n", "junction_connectors", "moved to [predict]"),
        ("[train]\nseed = 3\n", "seed", "--seed"),
        ("[predict]\nsnap = 1.0\n", "snap", "PredictConfig"),
        ("typo = 1\n", "typo", "description"),
    ],
)
def test_an_unknown_key_is_refused_naming_the_file_and_the_key(tmp_path, body, key, hint):
    path = write_row(tmp_path, "bad", body)
    with pytest.raises(RowError) as info:
        load_row(path)
    assert str(path) in str(info.value) and key in str(info.value) and hint in str(info.value)


def test_a_bad_value_is_refused_naming_the_file(tmp_path):
    path = write_row(tmp_path, "bad", "[model]\nsat_proposals = 48\ndense_aux = false\n")
    with pytest.raises(RowError, match="sat_proposals") as info:
        load_row(path)
    assert str(path) in str(info.value)


def test_check_rows_fails_on_a_bad_row(tmp_path, capsys):
    path = write_row(tmp_path, "bad", "[model]\nsd_gap_fill_m = 1.5\n")
    assert run_main(["--check-rows", str(path)]) == 1
    assert "sd_gap_fill_m" in capsys.readouterr().err
    assert run_main(["--check-rows", str(row_path("sat"))]) == 0


def test_the_generated_pipeline_is_what_smart_train_reads(tmp_path):
    row = load_row(row_path("sat_base"))
    pipeline = tmp_path / "pipeline.toml"
    pipeline.write_text(row.pipeline_text())
    cfg = load_train_config(pipeline)
    assert cfg.model == "smart_small" and cfg.schedule == "steps" and cfg.max_steps == 2137
    assert cfg.budget_clock == "cpu" and cfg.num_workers == 0  # the rest of pipelines/train_small.toml
    model = get_config(cfg.model, **cfg.overrides)
    assert model.modality == "sat" and not model.dense_aux and model.sat_proposals == 0
    assert model.decoder_sat_levels == 2  # what the row does not name stays the configuration's


def test_a_predict_row_changes_only_predict(tmp_path):
    pipeline = tmp_path / "pipeline.toml"
    pipeline.write_text(load_row(row_path("both_no_postprocess")).pipeline_text())
    cfg = load_train_config(pipeline)
    assert not cfg.predict.junction_connectors and cfg.predict.border_snap_m == 0.0
    assert get_config(cfg.model, **cfg.overrides) == get_config("smart_small", modality="both")


def test_a_fine_tuning_row_starts_each_seed_from_the_same_seeds_checkpoint(tmp_path):
    path = write_row(tmp_path, "sat_tuned", '[train]\ninit_weights = "out/runs/run_sat_s{seed}"\n')
    row = load_row(path)
    for seed in (0, 3):
        pipeline = tmp_path / f"pipeline{seed}.toml"
        pipeline.write_text(row.pipeline_text(seed=seed, max_minutes=20.0))
        cfg = load_train_config(pipeline)
        assert cfg.init_weights == f"out/runs/run_sat_s{seed}" and cfg.seed == seed
