# Every target creates the virtual environment on first use (.venv, pinned versions).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: serve test lint bench bench-cli bench-scene bench-detect bench-export bench-feasibility bench-study bench-transfer bench-library library-shipped load demos study study-scoop study-all clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,ray]'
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

## bench: planner timings beside bench/baseline.json (per iteration vs kinematics, plans with and without checks, batch plans/s, CLI cold start; BENCH_ARGS=--study adds the paper study, --study-instances N a reduced one with its CPU time)
bench: $(STAMP)
	$(BIN)/python bench/bench_planner.py $(BENCH_ARGS)

## bench-cli: the command line's wall and CPU time on a recording beside the targets (demo inspect first and second look, plan --method both --out; BENCH_ARGS=--recording /work/real/pour/d3 --compare <old checkout> --imports)
bench-cli: $(STAMP)
	$(BIN)/python bench/cli_bench.py $(BENCH_ARGS)

## bench-scene: where the 3D scene's time goes: per interaction REST vs a bare websocket client vs chromium (SwiftShader), messages, bytes, CPU (BENCH_ARGS=--grid 20 --trials 5)
bench-scene: $(STAMP)
	$(BIN)/python bench/scene_bench.py $(BENCH_ARGS)

## bench-detect: the task (pour / scoop) recognised in every shipped recording and every DEMOS folder, with its evidence and figures (DEMOS="/work/real/pour/d3 ...")
DEMOS ?=
bench-detect: $(STAMP)
	$(BIN)/python bench/task_detection.py $(foreach d,$(DEMOS),--demo $(d))

## bench-export: playback CSVs of the shipped demonstrations' plans, peak |q̇|, |q̈| vs the limits
bench-export: $(STAMP)
	$(BIN)/python bench/bench_export.py
## bench-feasibility: time of a 20 × 20 feasibility map, in one loop and through the worker pool
bench-feasibility: $(STAMP)
	$(BIN)/python bench/feasibility_grid.py

## bench-transfer: every shipped demonstration × ten container pairs × seeded bowl poses, both methods and lip rules
bench-transfer: $(STAMP)
	$(BIN)/python bench/transfer_robustness.py

## bench-study: study throughput (plans/s) per backend and the scaling from 1 to 2 workers
bench-study: $(STAMP)
	$(BIN)/python bench/study_backends.py

## bench-library: library planning vs each recording alone, region table, coverage curve, time (BENCH_ARGS=--demo adds the real pours, --ray the Ray backend)
bench-library: $(STAMP)
	$(BIN)/python bench/library_bench.py $(BENCH_ARGS)

## library-shipped: the committed coverage report of the shipped library (a few minutes on 2 cores)
library-shipped: $(STAMP)
	$(BIN)/motion-transfer library evaluate 'assets/demonstrations/demo[1-4]_*' --primary tomato_soup_can \
	    --passive bowl --regions 4x4 --instances-per-region 16 --seed 0 --workers 2 \
	    --name "shipped library" --out build/library_shipped
	mkdir -p assets/libraries/shipped
	cp build/library_shipped/coverage.json build/library_shipped/REPORT.md \
	    build/library_shipped/*.png assets/libraries/shipped/

## load: 64 clients against a server on loopback, a 5-minute soak with RSS before/after (SOAK=seconds), then 5 cycles of SCENE_TABS (50) scene tabs with the resting RSS of each (0: none)
SOAK ?= 300
SCENE_TABS ?= 50
load: $(STAMP)
	$(BIN)/python bench/load.py --clients 64 --soak-seconds $(SOAK) --scene-tabs $(SCENE_TABS)

## demos: regenerate the shipped synthetic demonstrations from their seeds
demos: $(STAMP)
	$(BIN)/motion-transfer demo synthesize

## study: the paper's Table I/II study (resumable), then its report in assets/studies/paper
study: $(STAMP)
	$(BIN)/motion-transfer experiment run assets/experiments/paper.json --out build/study/results.csv
	$(BIN)/motion-transfer experiment report build/study/results.csv --out assets/studies/paper

## study-scoop: the paper's protocol for scooping (the shipped scoop, spoon/ladle/cup × passive categories, C-frames vs baseline; resumable, ~5 min on 2 cores at load 6-17), then its report in assets/studies/scoop
study-scoop: $(STAMP)
	$(BIN)/motion-transfer experiment run assets/experiments/scoop.json --out build/scoop/results.csv
	$(BIN)/motion-transfer experiment report build/scoop/results.csv --out assets/studies/scoop

## study-all: every shipped demonstration × both lip rules × both methods (resumable; hours)
study-all: $(STAMP)
	$(BIN)/motion-transfer experiment run assets/experiments/all_demos.json --out build/study_all/results.csv
	$(BIN)/motion-transfer experiment report build/study_all/results.csv --out assets/studies/all_demos

clean:
	rm -rf $(VENV) build .pytest_cache .mypy_cache .ruff_cache
