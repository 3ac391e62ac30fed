# Every target creates the virtual environment on first use (.venv, pinned versions).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: serve test lint bench bench-export load demos study clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

## serve: the REST API on :8000 and the 3D scene on :8080 (embedded defaults)
serve: $(STAMP)
	$(BIN)/motion-transfer serve

## lint: ruff (lint + format check) and mypy
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

## test: lint, type check, then every test (API fuzz and browser tests included)
test: lint
	$(BIN)/pytest

## bench: planner timings (segmentation, planning, transfer with checks)
bench: $(STAMP)
	$(BIN)/python bench/bench_planner.py

## bench-export: playback CSVs of the shipped demonstrations' plans, peak |q̇|, |q̈| vs the limits
bench-export: $(STAMP)
	$(BIN)/python bench/bench_export.py

## load: concurrent clients against a server on loopback
load: $(STAMP)
	$(BIN)/python bench/load.py

## demos: regenerate the shipped synthetic demonstrations from their seeds
demos: $(STAMP)
	$(BIN)/motion-transfer demo synthesize

## study: the paper's Table I/II study (resumable), then its report in assets/studies/paper
study: $(STAMP)
	$(BIN)/motion-transfer experiment run assets/experiments/paper.json --out build/study/results.csv
	$(BIN)/motion-transfer experiment report build/study/results.csv --out assets/studies/paper

clean:
	rm -rf $(VENV) build .pytest_cache .mypy_cache .ruff_cache
