# Every target sets up .venv itself, so a fresh clone needs only python3 >= 3.11.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.installed-bench
# the project's bytecode, written once (only what changed is rewritten): every tri-sil start reads it instead of
# compiling 40k lines again, also where PYTHONDONTWRITEBYTECODE keeps Python from writing it itself
COMPILE := $(BIN)/python -m compileall -q autopilot simulator gcs_tools mavlink_dialect airframes benchmarks

# the hot loop compiled by mypyc (native/build.py) into .venv/native, loaded in place of these sources while
# they are unchanged; built again when one of them changes; pure Python wherever it cannot be built
NATIVE_SOURCES := $(shell sed -n 's/^    "\(.*\.py\)",$$/\1/p' native/build.py)
NATIVE_STAMP := $(VENV)/.native-built

.PHONY: venv native demo test bench soak lint clean

venv: $(STAMP)

native: $(NATIVE_STAMP)

# The same packages as pip would install, by uv (PyPI): a fresh install in ~20 s instead of ~75 s, with the
# site-packages' bytecode compiled as pip does (without it every process start compiles numpy, scipy and
# pymavlink again). pip is the fallback wherever uv cannot be had or fails.
INSTALL = $(BIN)/pip install --quiet uv && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python
PIP_INSTALL = $(BIN)/pip install --quiet

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(INSTALL) -e '.[dev]' || { $(PIP_INSTALL) --upgrade pip && $(PIP_INSTALL) -e '.[dev]'; }
	touch $(STAMP)

$(NATIVE_STAMP): $(STAMP) $(NATIVE_SOURCES) native/build.py native/loader.py
	$(BIN)/python -m native.build
	touch $(NATIVE_STAMP)

$(BENCH_STAMP): $(STAMP)
	$(INSTALL) -e '.[dev,bench]' || $(PIP_INSTALL) -e '.[dev,bench]'
	touch $(BENCH_STAMP)

demo: $(NATIVE_STAMP)
	@$(COMPILE)
	$(BIN)/python -m gcs_tools.demo

# the suite runs what users run (the compiled hot loop where it is built); then the pure-Python program's
# own tests of the compiled modules once more on the sources (tests/test_native.py flies both, bit for bit)
PURE_TESTS := tests/test_sim_physics.py tests/test_sim_kinematics.py tests/test_sim_torque_rotors.py \
	tests/test_sensors.py tests/test_allocation.py tests/test_control_law.py tests/test_fl_hinf.py \
	tests/test_model_consistency.py tests/test_interior_point.py tests/test_fast_packer.py tests/test_fast_parser.py

# Two pytest workers, one test file each at a time (module fixtures stay shared): a SIL test's simulator and
# autopilot take turns in lockstep, about one core between them, so two files in parallel use the machine's two
# cores (measured: 18m11s serial, 10m41s with two workers, on this 2-core machine). TEST_WORKERS=0: one process.
TEST_WORKERS ?= 2
XDIST = $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

test: $(NATIVE_STAMP)
	@$(COMPILE)
	$(BIN)/python -m pytest -q $(XDIST) --durations=15  # the slowest, for whoever keeps make test inside its 20 min
	TRI_NATIVE=0 $(BIN)/python -m pytest -q $(XDIST) -p no:cacheprovider $(PURE_TESTS)

bench: $(BENCH_STAMP) $(NATIVE_STAMP)  # about 20 min: every airframe, RotorPy beside us, 10 min of the real-time mode
	@$(COMPILE)
	$(BIN)/python -m benchmarks.run_all

soak: $(NATIVE_STAMP)  # an hour of simulated flight per airframe (~10-15 min wall each): memory and lockstep
	$(BIN)/python -m benchmarks.soak

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy autopilot simulator gcs_tools airframes native

clean:
	rm -rf $(VENV) build *.egg-info demo_output
