# smart — one Makefile for setup, the main job and the tests.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
SMART := $(VENV)/bin/smart
STAMP := $(VENV)/.installed

.PHONY: install dataset test lint bench demo clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	# torch is pinned here on purpose: its CPU wheel lies on the build machines.
	$(PIP) install -q torch==2.13.0
	$(PIP) install -q -e '.[test,ray]'
	touch $(STAMP)

install: $(STAMP)

PIPELINE ?= pipelines/sample.toml
dataset: $(STAMP)
	$(SMART) dataset build $(PIPELINE)

test: $(STAMP)
	$(PY) -m pytest tests

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks

DEMO := out/demo
demo: dataset
	mkdir -p $(DEMO)
	$(SMART) dataset split out/sample --geo-disjoint --cell-m 200 --val 0.25 --out out/sample/splits.json
	$(SMART) train pipelines/train_tiny.toml --data out/sample --out $(DEMO)/run --overwrite
	$(SMART) calibrate $(DEMO)/run --data out/sample --split train
	$(SMART) predict $(DEMO)/run --data out/sample --split val --out $(DEMO)/pred_smart.json
	$(SMART) baseline sd out/sample --split val --out $(DEMO)/pred_sd.json
	$(SMART) dataset gt out/sample --split val --out $(DEMO)/gt.json
	$(SMART) eval --gt $(DEMO)/gt.json --pred $(DEMO)/pred_smart.json --json > $(DEMO)/eval_smart.json
	$(SMART) eval --gt $(DEMO)/gt.json --pred $(DEMO)/pred_sd.json --json > $(DEMO)/eval_sd.json
	$(PY) -m smartmodel.demo $(DEMO)
	@echo "report: $(DEMO)/report.md"

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out
