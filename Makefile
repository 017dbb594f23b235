# aiactl: the two commands a newcomer types.
#   make reproduce   set everything up, then run `aiactl reproduce` (report in results/)
#   make test        set everything up, then run every test (C float + double, pytest)
#   make bench       the benchmarks (tables printed, JSON in build/bench/)
#   make lock        regenerate requirements/lock.txt from pyproject.toml (uv pip compile)
#   make test-latest the Python tests against the newest releases pyproject.toml allows;
#                    reports drift from the lock, never fails (build/latest/drift.txt)

PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
AIACTL  = $(VENV)/bin/aiactl
CMAKE  ?= cmake
GEN    := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")
OUT    ?= results

LOCK    = requirements/lock.txt
UV_VERSION = 0.13.15

.PHONY: all setup reproduce test test-c test-py test-latest bench lock clean

all: test

# A virtual environment with the package (C core built by scikit-build-core)
# and the test dependencies.  Re-run whenever sources change: pip rebuilds.
$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	@# pip itself comes from the lock (setup)

# Every Python dependency of build, run, test, docs and bench comes from the lock, with hashes;
# pyproject.toml keeps ranges for people who `pip install` the package.
setup: $(VENV)/bin/python
	$(PY) -m pip install -q --require-hashes -r $(LOCK)
	$(PY) -m pip install -q --no-build-isolation --no-deps .

# The lock: universal (every platform and Python >= 3.11), hashes, all extras and the build
# requirements (requirements/build.in).  uv is pinned so that the lock is made the same way.
lock: $(VENV)/bin/python
	$(PY) -m pip install -q "uv==$(UV_VERSION)"
	$(VENV)/bin/uv pip compile pyproject.toml requirements/build.in --all-extras --universal \
	    --python-version 3.11 --generate-hashes --custom-compile-command "make lock" -o $(LOCK)

# The newest releases pyproject.toml allows, in a venv of their own: drift is reported
# (versions that differ from the lock, and the tests that fail with them), main is not failed.
test-latest:
	$(PYTHON) -m venv .venv-latest
	.venv-latest/bin/python -m pip install -q --upgrade pip
	.venv-latest/bin/python -m pip install -q --upgrade "scikit-build-core>=0.10" "cffi>=1.16"
	.venv-latest/bin/python -m pip install -q --upgrade --upgrade-strategy eager --no-build-isolation ".[test]"
	.venv-latest/bin/python tools/drift.py --lock $(LOCK) --out build/latest -- \
	    .venv-latest/bin/python -m pytest -q tests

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
	rm -rf build $(OUT) .venv-latest
