# Two commands: `make run` (set up, then the main job) and `make test` (set up, then the tests).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint format bench

# The deep and marl extras (torch's CPU wheel, Stable-Baselines3, TorchRL, BenchMARL, VMAS) are
# in, so the adapters' tests run too: on a fresh machine they add about 66 s to the 79 s of the
# test extra alone (measured with --no-cache-dir).
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[test,deep,marl]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/territory reproduce

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(STAMP)
	$(BIN)/python scripts/bench/kinematic.py
