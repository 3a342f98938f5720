# Every target sets up .venv itself, so a fresh clone needs only python3 >= 3.11.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.installed-bench
# the project's bytecode, written once (only what changed is rewritten): every tri-sil start reads it instead of
# compiling 40k lines again, also where PYTHONDONTWRITEBYTECODE keeps Python from writing it itself
COMPILE := $(BIN)/python -m compileall -q autopilot simulator gcs_tools mavlink_dialect airframes benchmarks

.PHONY: venv demo test bench soak lint clean

venv: $(STAMP)

# The same packages as pip would install, by uv (PyPI): a fresh install in ~20 s instead of ~75 s, with the
# site-packages' bytecode compiled as pip does (without it every process start compiles numpy, scipy and
# pymavlink again). pip is the fallback wherever uv cannot be had or fails.
INSTALL = $(BIN)/pip install --quiet uv && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python
PIP_INSTALL = $(BIN)/pip install --quiet

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(INSTALL) -e '.[dev]' || { $(PIP_INSTALL) --upgrade pip && $(PIP_INSTALL) -e '.[dev]'; }
	touch $(STAMP)

$(BENCH_STAMP): $(STAMP)
	$(INSTALL) -e '.[dev,bench]' || $(PIP_INSTALL) -e '.[dev,bench]'
	touch $(BENCH_STAMP)

demo: $(STAMP)
	@$(COMPILE)
	$(BIN)/python -m gcs_tools.demo

test: $(STAMP)
	@$(COMPILE)
	$(BIN)/python -m pytest -q

bench: $(BENCH_STAMP)  # about 20 min: every airframe, RotorPy beside us, 10 min of the real-time mode
	@$(COMPILE)
	$(BIN)/python -m benchmarks.run_all

soak: $(STAMP)  # an hour of simulated flight per airframe (~10-15 min wall each): memory and lockstep
	$(BIN)/python -m benchmarks.soak

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy autopilot simulator gcs_tools airframes

clean:
	rm -rf $(VENV) build *.egg-info demo_output
