# Streamline GCS: every target sets up what it needs. See README.md.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
PYTHON ?= python3

.PHONY: run test fuzz bench lint setup setup-dev system-deps clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml | $(PY)
	$(PY) -m pip install -q -e .
	touch $@

$(STAMP): pyproject.toml | $(PY)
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

# Two passes (docs/testing.md): everything else, then the tests that measure the wall clock
# (marker realtime) and the browser ones, serially. Both passes run; the target fails if
# either does. Figures for make bench: out/test-*.xml, out/test-wall.json.
# TEST_WORKERS=2 runs the first pass on two pytest-xdist workers: not the default until it is
# shown stable on a quiet 2-core machine (docs/testing.md, "Parallel").
TEST_SERIAL_MARKS := realtime or browser
TEST_WORKERS ?= 0
test: setup-dev
	$(VENV)/bin/ruff check .
	@mkdir -p out
	@t0=$$(date +%s); rc=0; \
	$(VENV)/bin/pytest -q -rs -n $(TEST_WORKERS) --dist worksteal -m "not ($(TEST_SERIAL_MARKS))" \
		--junitxml=out/test-parallel.xml || rc=$$?; \
	$(VENV)/bin/pytest -q -rs -p no:xdist -m "$(TEST_SERIAL_MARKS)" \
		--junitxml=out/test-realtime.xml || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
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
