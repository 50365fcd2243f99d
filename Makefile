# One command each: `make benchmark` (the main job, quick default) and `make test`.
# Both create .venv and install the project on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
export MUJOCO_GL ?= egl

.PHONY: setup test test-fast lint benchmark benchmark-full bench-speed exactness clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	# CPU build of torch where a local wheel provides it (this project never needs a GPU);
	# elsewhere pip resolves torch from pyproject.toml as usual.
	$(PIP) install -q "torch==2.13.0" || true
	$(PIP) install -q -e ".[dev]"
	touch $@

test: setup
	$(PY) -m pytest -q -n 2

test-fast: setup  # the fast tier: no training, no subprocess (under a minute on 2 cores)
	$(PY) -m pytest -q -n 2 -m "not slow"

lint: setup
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .

benchmark: setup
	$(PY) scripts/benchmark.py

benchmark-full: setup
	$(PY) scripts/benchmark.py --full

bench-speed: setup
	$(PY) scripts/bench_speed.py

exactness: setup
	$(PY) scripts/measure_exactness.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
