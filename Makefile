# smart — one Makefile for setup, the main job and the tests.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
SMART := $(VENV)/bin/smart
STAMP := $(VENV)/.installed

.PHONY: install dataset test bench clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	# torch is pinned here on purpose: its CPU wheel lies on the build machines.
	$(PIP) install -q torch==2.13.0
	$(PIP) install -q -e '.[test,ray]'
	touch $(STAMP)

install: $(STAMP)

dataset: $(STAMP)
	$(SMART) dataset build pipelines/sample.toml --out out/sample --overwrite

test: $(STAMP)
	$(PY) -m pytest tests

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out
