"""Experiments as data: one TOML file a row (``rows/``), one runner (``python -m experiments.run``), one table
(``python -m experiments.table``) and the analysis scripts (``diagnostics/``). docs/experiments.md holds the results."""
