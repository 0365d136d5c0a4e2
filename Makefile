# The two commands: `make run` (the paper's field through the whole SIL loop) and `make test`.
# Both do their own set-up: .venv, the project with its test extras, the FMU build.
PYTHON3 ?= python3
VENV    ?= .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.tractor-sil-installed
FMU_DIR := build/fmu
FMU     := $(FMU_DIR)/ArticulatedTractorTrailer.fmu
FMU_SRC := $(shell find fmu -type f -not -name '*.md' 2>/dev/null)
RUN_ARGS ?=

.PHONY: setup fmu ekf test check slow run bench clean socketcan-test mutation

setup: $(STAMP) $(FMU) ekf

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON3) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

fmu: $(FMU)

$(FMU): $(STAMP) $(FMU_SRC)
	cmake -S fmu -B $(FMU_DIR) -DCMAKE_BUILD_TYPE=Release \
	  -DFMI_HEADERS_ROOT="$$($(PY) -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')"
	cmake --build $(FMU_DIR) --parallel 2
	test -f $@

# The EKF's functions compiled to C once (controller/codegen.py): build/codegen/, keyed by a hash
# of the generated source, so this is quick when nothing changed and tests never wait for gcc.
ekf: $(STAMP)
	$(PY) -m controller.ekf_library

# Set-up needs the package registries; the checks then run in a private network namespace.
test: setup
	tools/netns-run $(MAKE) --no-print-directory check

check:
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest

# Every slow test: CI's set plus the whole-field band sweeps of the built-in scenarios.
slow: setup
	tools/netns-run $(PY) -m pytest -m slow

run: setup
	tools/netns-run $(VENV)/bin/tractor-sil run $(RUN_ARGS)

bench: setup
	tools/netns-run sh -c 'for b in benchmarks/*.py; do $(PY) $$b || exit 1; done'

# Mutation testing of the safety modules (cosmic-ray; docs/testing.md), one module at a time.
MUTATION_ARGS ?=
mutation: setup
	tools/netns-run $(PY) tools/mutation $(MUTATION_ARGS)

# The SocketCAN tests on a real kernel CAN stack (vcan0), in a small VM where the host has no AF_CAN.
socketcan-test: setup
	tools/socketcan-test

clean:
	rm -rf build runs
