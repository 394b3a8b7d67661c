# eyelens: `make demo` runs the main job, `make test` runs every test. Both set themselves up.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
JOBS   ?= $(shell nproc 2>/dev/null || echo 2)
export CMAKE_BUILD_PARALLEL_LEVEL := $(JOBS)
export MPLBACKEND := Agg

.PHONY: demo test deps venv install ctest pytest sanitize dev bench clean

demo: install
	$(VENV)/bin/eyelens geometry --overwrite --out out/geometry
	$(VENV)/bin/eyelens run --overwrite --out out/baseline

# sanitize: the C++ tests again under AddressSanitizer (with leak checks) and UBSan.
test: install ctest sanitize pytest

deps:
	./scripts/install-deps.sh

$(VENV)/.stamp-venv:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q "scikit-build-core>=0.10" "pybind11>=2.12" numpy scipy gmsh matplotlib meshio pytest hypothesis "dask[distributed]"
	touch $@

venv: deps $(VENV)/.stamp-venv

# No build isolation: the venv already has the build backend, and the fixed build dir keeps
# repeated runs incremental.
install: venv
	$(PIP) install -q --no-build-isolation -Cbuild-dir=build/wheel ".[test]"
	$(PY) -c "import eyelens._core"

ctest: deps
	cmake -S . -B build/ctest -DCMAKE_BUILD_TYPE=Release -DEYELENS_TESTS=ON >/dev/null
	cmake --build build/ctest
	cd build/ctest && ctest --output-on-failure

pytest: install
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

clean:
	rm -rf build out $(VENV)
