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
	$(PY) -m pytest -n 2 tests

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks experiments
	$(VENV)/bin/ruff format --check src tests benchmarks experiments
	$(PY) -m experiments.run --check-rows
	$(VENV)/bin/mypy src

DEMO := out/demo
DEMO_WORLD_SEED ?= 5
DEMO_SEED ?= 0
# The demo: a small simulated world (labelled simulated; its OSM as loose as the real sample's, the real_sample
# profile of the held-out worlds) where the shipped recipe learns in minutes on 2 cores,
# smart_tiny trained on its geo-disjoint training split, evaluated on its validation split and on the real sample's.
demo: dataset
	mkdir -p $(DEMO)
	test -f $(DEMO)/world/world.json || $(SMART) sim city --seed $(DEMO_WORLD_SEED) --size-m 800 --scenarios 300 --osm-profile real_sample --out $(DEMO)/world > $(DEMO)/world.log
	cd $(DEMO)/world && $(abspath $(SMART)) dataset build pipeline.toml --out ../world_ds --no-preview --workers 2
	$(SMART) dataset split $(DEMO)/world_ds --geo-disjoint --cell-m 350 --val 0.25 --out $(DEMO)/world_ds/splits.json > /dev/null
	$(SMART) dataset register $(DEMO)/world_ds --split train > /dev/null
	$(SMART) dataset split out/sample --geo-disjoint --cell-m 200 --val 0.25 --out out/sample/splits.json > /dev/null
	OMP_NUM_THREADS=2 $(SMART) train pipelines/train_tiny.toml --data $(DEMO)/world_ds --out $(DEMO)/run --overwrite --seed $(DEMO_SEED)
	$(SMART) calibrate $(DEMO)/run --data $(DEMO)/world_ds --split train --frames 200
	for d in world:$(DEMO)/world_ds sample:out/sample; do n=$${d%%:*}; ds=$${d#*:}; \
	  $(SMART) predict $(DEMO)/run --data $$ds --split val --out $(DEMO)/pred_smart_$$n.json --no-progress && \
	  $(SMART) baseline sd $$ds --split val --out $(DEMO)/pred_sd_$$n.json && \
	  $(SMART) dataset gt $$ds --split val --out $(DEMO)/gt_$$n.json && \
	  $(SMART) eval --gt $(DEMO)/gt_$$n.json --pred $(DEMO)/pred_smart_$$n.json --json > $(DEMO)/eval_smart_$$n.json && \
	  $(SMART) eval --gt $(DEMO)/gt_$$n.json --pred $(DEMO)/pred_sd_$$n.json --json > $(DEMO)/eval_sd_$$n.json || exit 1; \
	done
	$(PY) -m smartmodel.demo $(DEMO) $(DEMO)/world_ds
	@echo "report: $(DEMO)/report.md"

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out
