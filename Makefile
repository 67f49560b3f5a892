# One virtual environment per clone; every target sets it up first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: setup run test bench lint

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,bench]'
	touch $@

setup: $(VENV)/.installed
	@command -v systemd-analyze >/dev/null || (apt-get update -q && apt-get install -y -q systemd) \
		|| echo "note: systemd-analyze not installed; the unit-file test will be skipped"

run: setup
	$(VENV)/bin/sitl run configs/scenarios/field-experiment.yaml --out out/field-experiment

test: setup
	$(PY) -m ruff check .
	$(PY) -m pytest -q

bench: setup
	$(PY) -m benchmarks
