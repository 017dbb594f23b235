# aiactl: the two commands a newcomer types.
#   make reproduce   set everything up, then run `aiactl reproduce` (report in results/)
#   make test        set everything up, then run every test (C float + double, the same
#                    under ASan/UBSan, the fuzz corpus replayed, pytest)
#   make fuzz        libFuzzer on every target of fuzz/ for FUZZ_SECONDS each (installs
#                    clang from Debian's packages when missing); findings in build/fuzz/
#   make bench       the benchmarks (tables printed, JSON in build/bench/)
#   make soak        the sweep signal/kill/corruption suite with many more trials (AIACTL_SOAK=1)
#   make docs        the documentation site -> build/docs/html (warnings are errors)
#   make lock        regenerate requirements.lock from pyproject.toml (uv pip compile)
#   make test-latest the Python tests against the newest releases pyproject.toml allows;
#                    reports drift from the lock, never fails (build/latest/drift.txt)

PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
AIACTL  = $(VENV)/bin/aiactl
CMAKE  ?= cmake
GEN    := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")
OUT    ?= results

LOCK    = requirements.lock
UV_VERSION = 0.13.15

# ctest runs the C tests on every core (each test is a process of its own)
CTEST_J ?= -j $(shell nproc 2>/dev/null || echo 2)

.PHONY: all setup reproduce test test-c test-asan test-py test-latest bench docs lock clean fuzz fuzz-clang soak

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
	ctest $(CTEST_J) --test-dir build/double --output-on-failure
	ctest $(CTEST_J) --test-dir build/float --output-on-failure

# The C tests (and the fuzz corpus replay) built with -fsanitize=address,undefined in
# both precisions: any report aborts the test.  -O1: the sanitized build compiles
# several times faster than at -O3 and the tests still take seconds.
ASAN_CMAKE = $(GEN) -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g" \
    -DAIACTL_SANITIZE=ON -DAIACTL_BUILD_BENCH=OFF
build/asan-double/CMakeCache.txt:
	$(CMAKE) -S . -B build/asan-double $(ASAN_CMAKE) >/dev/null
build/asan-float/CMakeCache.txt:
	$(CMAKE) -S . -B build/asan-float $(ASAN_CMAKE) -DAIACTL_USE_FLOAT=ON >/dev/null

test-asan: build/asan-double/CMakeCache.txt build/asan-float/CMakeCache.txt
	$(CMAKE) --build build/asan-double
	$(CMAKE) --build build/asan-float
	ctest $(CTEST_J) --test-dir build/asan-double --output-on-failure
	ctest $(CTEST_J) --test-dir build/asan-float --output-on-failure

# libFuzzer (clang): each target of fuzz/ runs FUZZ_SECONDS, in both precisions, starting
# from the committed seed corpus fuzz/corpus/<target> (read only); new inputs go to
# build/fuzz/corpus-<prec>/<target>, a finding to build/fuzz/<target>-crash-*, and the run
# stops with exit 1.  Add a finding to fuzz/corpus/<target>/ once fixed: make test replays it.
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?= controller closed_loop pneumatic fixed
FUZZ_PRECISIONS ?= double float
FUZZ_FLAGS ?=
CLANG ?= clang

fuzz-clang:
	@command -v $(CLANG) >/dev/null 2>&1 || { \
	    echo "make fuzz: installing clang (apt-get)" >&2; \
	    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends clang; }

build/fuzz-double/CMakeCache.txt: | fuzz-clang
	CC=$(CLANG) $(CMAKE) -S . -B build/fuzz-double $(GEN) -DCMAKE_BUILD_TYPE=Release \
	    -DAIACTL_FUZZ=ON -DAIACTL_SANITIZE=ON -DAIACTL_BUILD_TESTS=OFF -DAIACTL_BUILD_BENCH=OFF >/dev/null
build/fuzz-float/CMakeCache.txt: | fuzz-clang
	CC=$(CLANG) $(CMAKE) -S . -B build/fuzz-float $(GEN) -DCMAKE_BUILD_TYPE=Release -DAIACTL_USE_FLOAT=ON \
	    -DAIACTL_FUZZ=ON -DAIACTL_SANITIZE=ON -DAIACTL_BUILD_TESTS=OFF -DAIACTL_BUILD_BENCH=OFF >/dev/null

fuzz: $(foreach p,$(FUZZ_PRECISIONS),build/fuzz-$(p)/CMakeCache.txt)
	@set -e; for p in $(FUZZ_PRECISIONS); do $(CMAKE) --build build/fuzz-$$p; done; \
	for p in $(FUZZ_PRECISIONS); do for t in $(FUZZ_TARGETS); do \
	    mkdir -p build/fuzz/corpus-$$p/$$t; \
	    echo "== fuzz_$$t ($$p, $(FUZZ_SECONDS) s)" >&2; \
	    nice -n 10 build/fuzz-$$p/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 \
	        -artifact_prefix=build/fuzz/$$t-$$p- $(FUZZ_FLAGS) build/fuzz/corpus-$$p/$$t fuzz/corpus/$$t \
	        2>&1 | grep -E "^(#[0-9]+[[:space:]]+DONE|stat::number_of_executed_units|==[0-9]+==|broken promise|SUMMARY|artifact)" >&2 \
	        || true; \
	    if ls build/fuzz/$$t-$$p-* >/dev/null 2>&1; then echo "make fuzz: finding in build/fuzz/$$t-$$p-*" >&2; exit 1; fi; \
	done; done

# The Python tests on every core: a test file runs in one worker (its module fixtures, e.g. the
# browser page or the firmware build, are made once); PYTEST_WORKERS=0 runs them in this process.
PYTEST_WORKERS ?= $(shell nproc 2>/dev/null || echo 2)
test-py: setup
	$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile tests

test: test-c test-asan test-py

# tests/test_reliability.py with 60 Ctrl-C trials, 200 random damages and 400 bit flips (minutes)
soak: setup
	AIACTL_SOAK=1 $(PY) -m pytest -q tests/test_reliability.py

bench: setup build/double/CMakeCache.txt
	$(CMAKE) --build build/double
	$(PY) bench/run_all.py

# The site: user guide (docs/*.md), gallery (examples/python, run), API reference (docstrings),
# CLI reference (argparse).  Everything it needs is in the lock (the docs extra): setup installs it.
# A clean build every time: the gallery is re-run (sphinx-gallery would otherwise keep outputs
# of an earlier run, e.g. one in fast mode), the generated pages are rewritten.
docs: setup
	rm -rf build/docs docs/api docs/cli.rst docs/auto_examples docs/sg_execution_times.rst
	$(PY) -m sphinx -b html -W --keep-going -n -q docs build/docs/html
	@echo "site: build/docs/html/index.html"

clean:
	rm -rf build $(OUT) .venv-latest docs/api docs/cli.rst docs/auto_examples
