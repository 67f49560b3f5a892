# One virtual environment per clone; every target sets it up first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: setup run test bench lint

$(VENV)/.installed: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,bench]'
	# MAVProxy for tests/sitl_autopilot/test_mavproxy_udp.py: headless, without its GUI extras
	$(PY) -m pip install -q --no-deps 'MAVProxy>=1.8.75' 'pynmeagps>=1.0' 'defusedxml>=0.7'
	touch $@

setup: $(VENV)/.installed
	@command -v systemd-analyze >/dev/null || (apt-get update -q && apt-get install -y -q systemd) \
		|| echo "note: systemd-analyze not installed; the unit-file test will be skipped"

run: setup
	$(VENV)/bin/sitl run configs/scenarios/field-experiment.yaml --out out/field-experiment

# Two runs at once. The lockstep and unit tests take both cores at nice 19 (pytest-xdist, a
# file's tests on one worker so a module's run is made once), their output kept in a log until
# the end; the real-process and wall-clock tests (markers e2e, realtime) mostly wait on the
# clock, and at normal priority the kernel gives them a core whenever they are runnable.
test: setup
	$(PY) -m ruff check .
	@mkdir -p out
	nice -n 19 $(PY) -m pytest -q -p no:cacheprovider -m "not e2e and not realtime" \
		-n 2 --dist loadfile > out/lockstep-tests.log 2>&1 & lockstep=$$!; \
	$(PY) -m pytest -q -m "e2e or realtime"; e2e=$$?; \
	wait $$lockstep; status=$$?; cat out/lockstep-tests.log; \
	test $$e2e -eq 0 && test $$status -eq 0

bench: setup
	$(PY) -m benchmarks
