# The README's two commands: `make demo` (main job) and `make test` (test suite).
# Both create or update the Python 3.12 virtual environment in .venv themselves; the
# install (scripts/install_venv.sh) re-runs only when pyproject.toml or the install scripts
# change, so a second run installs nothing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench

$(STAMP): pyproject.toml scripts/install_venv.sh scripts/split_requirements.py
	PYTHON=$(PYTHON) VENV=$(VENV) bash scripts/install_venv.sh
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
