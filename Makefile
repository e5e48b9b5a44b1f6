# Set-up and everyday commands. Everything runs from a local .venv built on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: setup run demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# The CPU build of torch first: an open range would pull a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev,train,ray,onnx,torchrl]"
	touch $(STAMP)

setup: $(STAMP)  ## create .venv and install needsrl with its dev, train, ray, onnx and torchrl extras

run: setup  ## the main job: a short training run, its evaluation, and its episode GIF
	rm -rf runs/quick
	$(BIN)/needsrl train --out runs/quick --quiet total_env_steps=128000
	$(BIN)/needsrl evaluate runs/quick --episodes 100 --target evasive
	$(BIN)/needsrl render --run runs/quick --out runs/quick/render --target evasive

demo: setup  ## a scripted episode (greedy team vs evasive target) as a GIF and a needs plot
	$(BIN)/needsrl render --episodes 1 --out runs/demo

test: setup  ## the test suite
	$(BIN)/pytest

lint: setup
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

bench: setup  ## the benchmarks recorded in BENCHMARKS.md
	$(BIN)/needsrl bench env
	$(BIN)/needsrl bench maps
	$(BIN)/needsrl bench train
	$(BIN)/needsrl bench learn --minutes 30

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache .hypothesis
