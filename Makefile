# aiactl: the two commands a newcomer types.
#   make reproduce   set everything up, then run `aiactl reproduce` (report in results/)
#   make test        set everything up, then run every test (C float + double, pytest)
#   make bench       the benchmarks (tables printed, JSON in build/bench/)

PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
AIACTL  = $(VENV)/bin/aiactl
CMAKE  ?= cmake
GEN    := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")
OUT    ?= results

.PHONY: all setup reproduce test test-c test-py bench clean

all: test

# A virtual environment with the package (C core built by scikit-build-core)
# and the test dependencies.  Re-run whenever sources change: pip rebuilds.
$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

setup: $(VENV)/bin/python
	$(PY) -m pip install -q "scikit-build-core>=0.10" "cffi>=1.16" "numpy>=1.26" "scipy>=1.11" \
	    "matplotlib>=3.8" "pytest>=7.4" "control>=0.10"
	$(PY) -m pip install -q --no-build-isolation ".[test]"

reproduce: setup
	$(AIACTL) reproduce --out $(OUT)

build/double/CMakeCache.txt:
	$(CMAKE) -S . -B build/double $(GEN) -DCMAKE_BUILD_TYPE=Release >/dev/null
build/float/CMakeCache.txt:
	$(CMAKE) -S . -B build/float $(GEN) -DCMAKE_BUILD_TYPE=Release -DAIACTL_USE_FLOAT=ON >/dev/null

test-c: build/double/CMakeCache.txt build/float/CMakeCache.txt
	$(CMAKE) --build build/double
	$(CMAKE) --build build/float
	ctest --test-dir build/double --output-on-failure
	ctest --test-dir build/float --output-on-failure

test-py: setup
	$(PY) -m pytest -q tests

test: test-c test-py

bench: setup build/double/CMakeCache.txt
	$(CMAKE) --build build/double
	$(PY) bench/run_all.py

clean:
	rm -rf build $(OUT)
