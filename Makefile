# Two commands for a fresh machine (see README):
#   make run    set everything up, build the FMUs, run the main job
#   make test   set everything up, build the FMUs, run the test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out

.PHONY: run test build lint benchmark clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

build: $(VENV)/.installed
	$(PY) build.py

run: build
	$(PY) -m harness reproduce --quick --out $(OUT)/reproduce
	$(PY) -m harness validate --out $(OUT)/validation
	@echo "main job done: $(OUT)/reproduce/README.md and $(OUT)/validation/report.html"

test: build
	$(PY) -m pytest -q

lint: $(VENV)/.installed
	$(PY) -m ruff check . && $(PY) -m ruff format --check .

benchmark: build
	$(PY) benchmarks/run_all.py

clean:
	rm -rf build $(OUT)
