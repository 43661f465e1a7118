# The two commands a fresh machine needs are `make run` and `make test` (see README.md).
# Each creates .venv/ in the repository root if needed and installs windtwin into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
WARM := $(VENV)/.numba-warm
PYC := $(VENV)/.bytecode
SOURCES := $(shell find src ros_ws/src -name '*.py' -not -path '*/build/*')

.PHONY: run test venv bench clean

$(STAMP): requirements.lock requirements-data.lock pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps -r requirements-data.lock
	$(BIN)/python -m pip install -q --no-deps -e .
	$(BIN)/python -m pip install -q --no-deps -e ros_ws/src/windtwin_ros
	touch $(STAMP)

# the compiled kernels (numba, the default: windtwin.compiled) compiled once into their cache, so
# that no run and no test pays the compilation; again whenever their source changes
$(WARM): $(STAMP) src/windtwin/aero/jitted.py src/windtwin/linear/jitted.py src/windtwin/cosim/bonds_jitted.py
	$(BIN)/python -m windtwin.cosim.warm_kernel
	touch $(WARM)

# windtwin's own bytecode written beside its sources: an environment with PYTHONDONTWRITEBYTECODE
# set (these machines' is) otherwise compiles every module from source in every process, six
# node processes at each bring-up; compileall writes it regardless and skips what is current
$(PYC): $(STAMP) $(SOURCES)
	$(BIN)/python -m compileall -q src ros_ws/src/windtwin_ros/windtwin_ros
	touch $(PYC)

venv: $(WARM) $(PYC)

run: $(WARM) $(PYC)
	$(BIN)/windtwin main

test: $(WARM) $(PYC)
	$(BIN)/python -m pytest tests

bench: $(WARM) $(PYC)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) out build
