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

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(BENCH_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[dev,bench]'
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
