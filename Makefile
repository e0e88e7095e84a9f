# Two commands for a fresh machine (see README):
#   make run    set everything up, build the FMUs, run the main job
#   make test   set everything up, build the FMUs, run the test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out
# OS packages, each with the check that it is there: a C compiler and the Python headers for the
# FMUs' binaries (fmu_src/bridge, fmu_src/native), the MinGW cross compiler for the native FMUs'
# win64 DLLs and wine64 to run them (Debian's is /usr/lib/wine/wine64, not on PATH), valgrind
# for one test, libtbb12 for the ecos command-line tool that tests the
# native FMUs in a host without Python, clang and cmake to build the native FMUs' sources as an
# importer does (fmpy compile, ecos compile). Installed with apt-get when missing and we may (root on
# Debian/Ubuntu); otherwise build.py and the tests say what is missing.
HAS_PYTHON_H := $(shell $(PYTHON) -c "import os, sysconfig; print(int(os.path.isfile(os.path.join(sysconfig.get_paths()['include'], 'Python.h'))))")
OS_CHECKS := gcc:"command -v cc" clang:"command -v clang" cmake:"command -v cmake" \
	valgrind:"command -v valgrind" \
	libtbb12:"/sbin/ldconfig -p | grep -q libtbb.so.12" python3-dev:"test $(HAS_PYTHON_H) = 1" \
	gcc-mingw-w64-x86-64-win32:"command -v x86_64-w64-mingw32-gcc" \
	wine64:"command -v wine64 || test -x /usr/lib/wine/wine64"

.PHONY: run test build lint benchmark clean os-packages

os-packages:
	@missing=""; for item in $(OS_CHECKS); do \
	  package=$${item%%:*}; check=$${item#*:}; eval "$$check" >/dev/null 2>&1 || missing="$$missing $$package"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing OS packages:$$missing"; \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null \
	      || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; }; \
	  else echo "missing OS packages:$$missing (install them, e.g. with apt-get)"; fi; \
	fi

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

build: os-packages $(VENV)/.installed
	$(PY) build.py

run: build
	$(PY) -m harness reproduce --quick --out $(OUT)/reproduce
	$(PY) -m harness validate --out $(OUT)/validation
	$(PY) -m harness validate --fmu build/TractorSemitrailerNative.fmu --out $(OUT)/validation_semitrailer
	$(PY) -m harness trailer-study --out $(OUT)/trailer_study
	$(PY) -m harness curve-study --quick --out $(OUT)/curve_study
	$(PY) -m harness real-road --out $(OUT)/real_road
	$(PY) -m harness compare --quick --out $(OUT)/compare
	$(PY) -m harness ssp --iri 2 --seed 0 --length 1000 --speed 80 --crossfall 2 \
	    --out $(OUT)/toolchain/system.ssp
	$(PY) -m harness ssp-check $(OUT)/toolchain/system.ssp --out $(OUT)/toolchain/check.csv
	@echo "main job done: $(OUT)/reproduce/README.md, $(OUT)/validation/report.html, $(OUT)/validation_semitrailer/report.html, $(OUT)/trailer_study/report.html, $(OUT)/curve_study/report.html, $(OUT)/real_road/report.md, $(OUT)/compare/report.html and $(OUT)/toolchain/check.csv"

test: build
	$(PY) -m pytest -q

lint: $(VENV)/.installed
	$(PY) -m ruff check . && $(PY) -m ruff format --check .

benchmark: build
	$(PY) benchmarks/run_all.py

clean:
	rm -rf build $(OUT)
