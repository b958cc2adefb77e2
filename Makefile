# Streamline GCS: every target sets up what it needs. See README.md.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
PYTHON ?= python3

.PHONY: run test fuzz bench lint setup setup-dev system-deps clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml setup.py sim_bridge/_hotloop.c sim_bridge/_hotloop_outer.c sim_bridge/_hotloop.h | $(PY)
	$(PY) -m pip install -q -e .
	touch $@

$(STAMP): pyproject.toml setup.py sim_bridge/_hotloop.c sim_bridge/_hotloop_outer.c sim_bridge/_hotloop.h | $(PY)
	$(PY) -m pip install -q -e '.[dev]'
	touch $@ $(VENV)/.installed

setup: $(VENV)/.installed
setup-dev: $(STAMP) system-deps

# Debian packages the tests need (headless Chromium for the browser tests, socat for serial).
system-deps:
	@bash scripts/system-deps.sh

# The main job: the web GCS with an embedded simulated vehicle; prints the URL with its token.
run: $(VENV)/.installed
	$(VENV)/bin/gcs serve --sim

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# Three passes (docs/testing.md). Pass 1: the tests that never wait on the wall clock (pure,
# lockstep in-process flights, parsers, web API in lockstep) on TEST_WORKERS pytest-xdist
# workers (2: this machine's cores). Pass 2, the wire pass: the MAVLink tests whose simulator
# child is paced at K x wall clock (marker mavlink, neither realtime nor browser) on
# WIRE_WORKERS workers side by side; each needs a fraction of a core, so two fit beside a
# busy core, and no CPU-bound lockstep flight runs beside them (STREAMLINE_WIRE_PASS=1 tells
# the workers so). Pass 3, serially: what shares the cores with nothing: the wall-clock
# measurements (realtime) and Chromium (browser). Every pass runs; the target fails if any
# does. Figures for make bench: out/test-*.xml, out/test-wall.json.
TEST_SERIAL_MARKS := realtime or browser
TEST_WIRE_MARKS := mavlink and not ($(TEST_SERIAL_MARKS))
TEST_WORKERS ?= 2
WIRE_WORKERS ?= 2
test: setup-dev
	$(VENV)/bin/ruff check .
	@mkdir -p out
	@t0=$$(date +%s); rc=0; \
	$(VENV)/bin/pytest -q -rs -n $(TEST_WORKERS) --dist worksteal \
		-m "not (mavlink or $(TEST_SERIAL_MARKS))" --junitxml=out/test-parallel.xml || rc=$$?; \
	STREAMLINE_WIRE_PASS=1 $(VENV)/bin/pytest -q -rs -n $(WIRE_WORKERS) --dist worksteal \
		-m "$(TEST_WIRE_MARKS)" --junitxml=out/test-wire.xml || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
	$(VENV)/bin/pytest -q -rs -p no:xdist -m "$(TEST_SERIAL_MARKS)" \
		--junitxml=out/test-serial.xml || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
	echo "{\"wall_s\": $$(( $$(date +%s) - t0 )), \"exit\": $$rc}" > out/test-wall.json; \
	cat out/test-wall.json; exit $$rc

# Fresh random examples, many of them, for the hostile-input tests (make test is derandomized).
fuzz: setup-dev
	HYPOTHESIS_PROFILE=fuzz FUZZ_EXAMPLES=2000 $(VENV)/bin/pytest -q tests/test_web_fuzz.py \
		tests/test_mission_limits.py tests/test_web_hostile.py

bench: $(STAMP)
	$(PY) -m bench.run_all

clean:
	rm -rf $(VENV) out .pytest_cache
