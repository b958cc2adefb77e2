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

test: setup-dev
	$(VENV)/bin/ruff check .
	$(VENV)/bin/pytest -q -rs

# Fresh random examples, many of them, for the hostile-input tests (make test is derandomized).
fuzz: setup-dev
	HYPOTHESIS_PROFILE=fuzz FUZZ_EXAMPLES=2000 $(VENV)/bin/pytest -q tests/test_web_fuzz.py \
		tests/test_mission_limits.py tests/test_web_hostile.py

bench: $(STAMP)
	$(PY) -m bench.run_all

clean:
	rm -rf $(VENV) out .pytest_cache
