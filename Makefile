# The README's two commands: `make demo` (main job) and `make test` (test suite).
# Both create or update the Python 3.12 virtual environment in .venv themselves; the
# install re-runs only when pyproject.toml changes, so a second run installs nothing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 12), f"need Python 3.12, got {sys.version.split()[0]} (see .python-version)"'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install setuptools wheel "numpy<2.3"
	@# pybullet has no wheel for 3.12: build it against numpy (no build isolation), so
	@# getCameraImage returns arrays instead of 200k-element tuples (~10 ms per frame saved).
	@$(PY) -c 'import sys, pybullet; sys.exit(0 if pybullet.isNumpyEnabled() else 1)' >/dev/null 2>&1 || \
		$(PY) -m pip install --force-reinstall --no-deps --no-build-isolation --no-cache-dir "pybullet==3.2.7"
	$(PY) -m pip install -e ".[dev]"
	@touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/demo.py

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest

lint: $(STAMP)
	$(PY) -m ruff check . && $(PY) -m ruff format --check .

bench: $(STAMP)
	$(PY) scripts/bench_acmap.py
