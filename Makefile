# One command each: `make benchmark` (the main job, quick default) and `make test`.
# Both create .venv and install the project with the tested versions (constraints.txt) on first use;
# `make benchmark` installs only what it needs ([train]), `make test` everything the tests use ([dev]).
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
export MUJOCO_GL ?= egl

.PHONY: setup setup-train test test-fast lint benchmark benchmark-full envelope bench-speed exactness clean

$(VENV)/bin/python:
	python3 -m venv $(VENV)

setup-train: $(VENV)/.train
$(VENV)/.train: pyproject.toml constraints.txt | $(VENV)/bin/python
	$(PIP) install -q -c constraints.txt -e ".[train]"
	touch $@

setup: $(VENV)/.dev
$(VENV)/.dev: pyproject.toml constraints.txt | $(VENV)/bin/python
	$(PIP) install -q -c constraints.txt -e ".[dev]"
	touch $@ $(VENV)/.train

test: setup
	$(PY) -m pytest -q -n 2

test-fast: setup  # the fast tier: no training, no subprocess (under a minute on 2 cores)
	$(PY) -m pytest -q -n 2 -m "not slow"

lint: setup
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .

benchmark: setup-train
	$(VENV)/bin/quad-env benchmark

benchmark-full: setup-train
	$(VENV)/bin/quad-env benchmark --full

envelope: setup-train
	$(VENV)/bin/quad-env envelope

bench-speed: setup-train
	$(VENV)/bin/quad-env bench-speed

exactness: setup-train
	$(VENV)/bin/quad-env exactness

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
