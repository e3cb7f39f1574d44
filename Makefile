# Two commands for a fresh clone:  make reproduce   and   make test
# python3.11 if it is on the path, else python3 (which must then be 3.11)
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NBVAL  := --nbval --nbval-current-env --nbval-sanitize-with tests/nbval_sanitize.cfg \
          --nbval-cell-timeout=120 --nbval-kernel-startup-timeout=120
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: venv reproduce test lint notebooks data benchmarks clean

venv: $(STAMP)

# Rebuilt whenever the pinned environment or the package metadata change.
$(STAMP): environment.txt pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null || \
	  { echo "Python 3.11 not found (PYTHON=$(PYTHON)): set PYTHON=/path/to/python3.11"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r environment.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

## Execute every notebook (without touching the committed ones), write figures/ and figures/summary.md
reproduce: venv
	$(BIN)/python scripts/reproduce.py

## Lint, unit and property tests, then every notebook under strict nbval
test: venv
	$(BIN)/ruff check .
	$(BIN)/python -m pytest tests
	$(BIN)/python -m pytest $(NBVAL) notebooks

lint: venv
	$(BIN)/ruff check .

## Re-execute the notebooks in place (refreshes the outputs nbval compares against)
notebooks: venv
	$(BIN)/python scripts/reproduce.py --in-place

## Regenerate data/ bit for bit from the simulated robot
data: venv
	$(BIN)/python -m paperlib.datasets

benchmarks: venv
	$(BIN)/python -m pip install --quiet --no-deps -r benchmarks/requirements.txt
	$(BIN)/python benchmarks/bench_identify.py
	$(BIN)/python benchmarks/bench_whatif.py
	$(BIN)/python benchmarks/bench_robot.py
	$(BIN)/python benchmarks/bench_fleet.py

clean:
	rm -rf figures .pytest_cache .ruff_cache .hypothesis
