# eyelens: `make demo` runs the main job, `make test` runs every test. Both set themselves up.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
JOBS   ?= $(shell nproc 2>/dev/null || echo 2)
export CMAKE_BUILD_PARALLEL_LEVEL := $(JOBS)
export MPLBACKEND := Agg
# pipefail: a failing pip is not hidden by the filter on its output.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c

# What the installed package is built from: a change to any of these rebuilds it (incrementally).
SOURCES := CMakeLists.txt pyproject.toml $(shell find cpp python scenes -type f \
             ! -name '*.so' ! -name '*.pyc' ! -path '*/__pycache__/*' 2>/dev/null)
# The test extra, read from pyproject.toml so that it is named in one place.
TEST_DEPS = $(shell $(PY) -c "import tomllib; print(' '.join(repr(d) for d in \
              tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['test']))")

.PHONY: demo test deps venv install install-test ctest pytest sanitize dev bench clean

demo: install
	$(VENV)/bin/eyelens geometry --overwrite --out out/geometry
	$(VENV)/bin/eyelens run --overwrite --out out/baseline

# sanitize: the C++ tests again under AddressSanitizer (with leak checks) and UBSan.
test: install-test ctest sanitize pytest

deps:
	./scripts/install-deps.sh

# The build backend only: the runtime dependencies come with the package (pyproject.toml).
# (Named for its contents: a venv made before setuptools-scm was a build requirement gets it.)
$(VENV)/.stamp-build-deps:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q "scikit-build-core>=0.10" "pybind11>=2.12" "setuptools-scm>=8"
	touch $@

venv: deps $(VENV)/.stamp-build-deps

# No build isolation: the venv already has the build backend, and the fixed build dir keeps
# repeated runs incremental. -v shows the build's own progress lines.
$(VENV)/.stamp-install: $(VENV)/.stamp-build-deps $(SOURCES)
	@echo "building the C++ core (≈ 3 min on 2 cores the first time, under a minute after a small change)…"
	$(PIP) install -v --no-build-isolation -Cbuild-dir=build/wheel . 2>&1 \
	  | grep --line-buffered -v -E '^ *(Requirement already satisfied|Using cached|Link requires|Skipping link|Found link)'
	$(PY) -c "import eyelens._core"
	touch $@

install: venv $(VENV)/.stamp-install

$(VENV)/.stamp-test: $(VENV)/.stamp-build-deps pyproject.toml
	$(PIP) install -q $(TEST_DEPS)
	touch $@

install-test: install $(VENV)/.stamp-test

# The C++ tests in the wheel's own build directory: only the tests compile, the core is reused.
ctest: install
	cmake -S . -B build/wheel -DEYELENS_TESTS=ON >/dev/null
	cmake --build build/wheel
	cd build/wheel && ctest --output-on-failure

pytest: install-test
	cd tests && ../$(PY) -m pytest -q

# Debug build of the core and the gtests only (no Python module); any report fails the run.
sanitize: deps
	cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DEYELENS_TESTS=ON -DEYELENS_SANITIZE=ON >/dev/null
	cmake --build build/asan
	cd build/asan && ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --output-on-failure

# Developer loop: build the module in place so `PYTHONPATH=python` picks it up.
dev: venv
	cmake -S . -B build/dev -DEYELENS_PYTHON=ON -DEYELENS_DEV_INPLACE=ON -DEYELENS_TESTS=ON \
	  -Dpybind11_DIR=$$($(PY) -c "import pybind11; print(pybind11.get_cmake_dir())") >/dev/null
	cmake --build build/dev

# Only what the targets above create (out/ may hold the user's own results beside the demo's).
clean:
	rm -rf build/wheel build/ctest build/asan build/dev out/geometry out/baseline $(VENV)
	rmdir build out 2>/dev/null || true
