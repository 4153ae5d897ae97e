"""experiments.table's defaults table for rows trained on other data (``--defaults-suffix``): the suffixed rows stand
in for sd / sat / both, a missing one stays missing (never the shipped row in its place); and the recall it prints
beside the APs."""

import math

from experiments.table import HEURISTIC, defaults_rows, recall_at


def test_suffixed_rows_stand_in_for_the_defaults_and_a_missing_one_stays_missing():
    rows = {HEURISTIC: {"DET_l": 0.01}, "sd": {"DET_l": 0.1}, "sat": {"DET_l": 0.3}, "sat_mix4": {"DET_l": 0.31}}
    assert defaults_rows(rows) == {HEURISTIC: rows[HEURISTIC], "sd": rows["sd"], "sat": rows["sat"]}
    assert defaults_rows(rows, "_mix4") == {HEURISTIC: rows[HEURISTIC], "sat": rows["sat_mix4"]}
    assert defaults_rows({"sat_mix4": {"DET_l": 0.31}}, "_mix4") == {"sat": {"DET_l": 0.31}}


def test_named_rows_stand_in_for_their_modality_only():
    rows = {"sd": {"DET_l": 0.1}, "sat": {"DET_l": 0.3}, "sat_fast": {"DET_l": 0.32}, "both": {"DET_l": 0.35}}
    picked = defaults_rows(rows, named={"sat": "sat_fast", "both": "both_fast"})
    assert picked == {"sd": rows["sd"], "sat": rows["sat_fast"]}  # both_fast missing: no shipped both in its place


def test_recall_counts_gt_lanes_matched_within_a_threshold_and_is_nan_without_the_counts():
    d = {"tp_per_threshold": {"1.0": 174, "2.0": 1179}, "n_gt": 38949}
    assert recall_at(d, "1.0") == 174 / 38949 and recall_at(d, "2.0") == 1179 / 38949
    assert math.isnan(recall_at(d, "3.0")) and math.isnan(recall_at({"n_gt": 10}, "1.0"))
    assert math.isnan(recall_at({"tp_per_threshold": {"1.0": 0}, "n_gt": 0}, "1.0"))
