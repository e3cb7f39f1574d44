# Two commands for a fresh clone:  make reproduce   and   make test
# Python 3.11, 3.12 or 3.13. The default is python3.11 (else python3), what CI runs, in .venv;
# `make PYTHON=python3.13 test` uses another interpreter in its own .venv-3.13, so switching
# never mixes two environments.
PYTHON ?= $(if $(shell scripts/find_python.sh python3.11),python3.11,python3)
PYTHON_EXE := $(shell scripts/find_python.sh $(PYTHON))
PYVER  := $(shell $(PYTHON_EXE) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)
VENV   ?= $(if $(filter 3.11,$(PYVER)),.venv,.venv-$(PYVER))
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Notebooks run NB_JOBS at a time (each in its own kernel; default 2, for two cores), under
# nbval and in make reproduce / make notebooks; NB_JOBS=1 runs them one after the other.
NB_JOBS ?= 2
NBVAL  := --nbval --nbval-current-env --nbval-sanitize-with tests/nbval_sanitize.cfg \
          -p tests.nbval_order \
          --nbval-cell-timeout=120 --nbval-kernel-startup-timeout=120 \
          $(if $(filter 1,$(NB_JOBS)),,-n $(NB_JOBS) --dist loadfile)
# The rendered book has its own environment (book/requirements.txt), apart from the pins above.
BOOK_VENV  := .venv-book
BOOK_STAMP := $(BOOK_VENV)/.installed
# make lab: where, on which port, with which token (default: a new random one), and any
# further JupyterLab options (LAB_ARGS=...).
LAB_DIR  ?= notebooks
LAB_PORT ?= 8888
LAB_TOKEN ?=
LAB_ARGS ?=
export PYDEVD_DISABLE_FILE_VALIDATION := 1
# No progress bar where outputs are kept or compared (tests, nbval, the notebook runs):
# a bar's widget state would end up in a stored notebook. `make lab` turns them back on.
export PAPERLIB_PROGRESS := 0

.PHONY: venv reproduce test test-core test-pythons lint notebooks data benchmarks lab book \
        student clean

venv: $(STAMP)

# Rebuilt whenever the pinned environment or the package metadata change.
$(STAMP): environment.txt pyproject.toml
	@case "$(PYVER)" in 3.11|3.12|3.13) ;; *) \
	  echo "Python 3.11, 3.12 or 3.13 not found (PYTHON=$(PYTHON) is '$(PYVER)'):" \
	       "set PYTHON=/path/to/python3.11 (or 3.12, 3.13)"; exit 1;; esac
	@test ! -x $(BIN)/python || $(BIN)/python -c 'import sys; sys.exit(sys.version_info[:2] != tuple(map(int, "$(PYVER)".split("."))))' \
	  || { echo "$(VENV) holds another Python than $(PYVER): recreating it"; rm -rf $(VENV); }
	test -x $(BIN)/python || $(PYTHON_EXE) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r environment.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

## Execute every notebook (without touching the committed ones), write figures/ and figures/summary.md
reproduce: venv
	$(BIN)/python scripts/reproduce.py --jobs $(NB_JOBS)

## Lint, unit and property tests, the browser tests (JupyterLab and the book), strict nbval
test: venv book
	$(BIN)/ruff check .
	$(BIN)/python -m pytest tests --ignore=tests/browser
	$(BIN)/python -m pytest tests/browser
	$(BIN)/python -m pytest $(NBVAL) notebooks

## Unit tests and strict nbval only (what test-pythons runs on each interpreter)
test-core: venv
	$(BIN)/python -m pytest tests --ignore=tests/browser
	$(BIN)/python -m pytest $(NBVAL) notebooks

## test-core on every one of Python 3.11, 3.12 and 3.13 that is installed
test-pythons:
	@found=""; for v in 3.11 3.12 3.13; do \
	  exe=$$(scripts/find_python.sh python$$v); \
	  if [ -z "$$exe" ]; then echo "=== Python $$v: not found, skipped"; continue; fi; \
	  echo "=== Python $$v: $$exe"; \
	  $(MAKE) --no-print-directory PYTHON=$$exe test-core || exit 1; \
	  found="$$found $$v"; \
	done; echo "=== unit tests and nbval passed on Python$$found"

lint: venv
	$(BIN)/ruff check .

## Re-execute the notebooks in place (refreshes the outputs nbval compares against)
notebooks: venv
	$(BIN)/python scripts/reproduce.py --in-place --jobs $(NB_JOBS)

# JupyterLab's defaults for this venv: no "get notified about Jupyter news?" pop-up and no
# update check (overrides.json of the venv's lab settings; a user's own settings still win)
LAB_OVERRIDES := $(VENV)/share/jupyter/lab/settings/overrides.json
$(LAB_OVERRIDES): Makefile | $(STAMP)
	mkdir -p $(dir $@)
	printf '%s\n' '{"@jupyterlab/apputils-extension:notification":' \
	  '  {"fetchNews": "false", "checkForUpdates": false}}' > $@

## JupyterLab on the notebooks, for working interactively (Ctrl-C stops it)
lab: venv $(LAB_OVERRIDES)
	@token=$(LAB_TOKEN); [ -n "$$token" ] || token=$$($(BIN)/python -c 'import secrets; print(secrets.token_hex(16))'); \
	echo "JupyterLab on $(LAB_DIR)/ at  http://127.0.0.1:$(LAB_PORT)/lab?token=$$token" \
	     " (another port: make lab LAB_PORT=8890; Ctrl-C stops it)"; \
	exec env PAPERLIB_PROGRESS= $(BIN)/jupyter lab --ServerApp.root_dir=$(LAB_DIR) --ServerApp.ip=127.0.0.1 \
	  --ServerApp.port=$(LAB_PORT) --ServerApp.port_retries=0 --ServerApp.open_browser=False \
	  --IdentityProvider.token=$$token $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

$(BOOK_STAMP): book/requirements.txt
	@case "$(PYVER)" in 3.11|3.12|3.13) ;; *) \
	  echo "Python 3.11, 3.12 or 3.13 not found (PYTHON=$(PYTHON)): set PYTHON=/path/to/python3.11"; \
	  exit 1;; esac
	test -x $(BOOK_VENV)/bin/python || $(PYTHON_EXE) -m venv $(BOOK_VENV)
	$(BOOK_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(BOOK_VENV)/bin/python -m pip install --quiet -r book/requirements.txt
	touch $(BOOK_STAMP)

## The static HTML book of the notebooks with their stored outputs: build/book/html/index.html
# The animations the notebooks link live in figures/ (not committed): a notebook whose GIF is
# missing is run first, into figures/ only (reproduce.py without --in-place); if it cannot
# run, its page says the animation needs make reproduce.
book: $(BOOK_STAMP)
	@missing=$$($(BOOK_VENV)/bin/python scripts/book.py --missing-figures) || exit 1; \
	for n in $$missing; do \
	  echo "book: the animation of notebook $$n is missing from figures/: running it"; \
	  { $(MAKE) --no-print-directory venv && $(BIN)/python scripts/reproduce.py --only $$n; } \
	    || echo "book: notebook $$n did not run; its page says the animation needs make reproduce"; \
	done
	$(BOOK_VENV)/bin/python scripts/book.py

## Copies of the notebooks for handing out, in student/: no answers, an empty code cell after
## each exercise, the stored outputs that give an answer away cleared (make lab LAB_DIR=student)
student:
	$(PYTHON_EXE) scripts/student.py

## Regenerate data/ bit for bit from the simulated robot
data: venv
	$(BIN)/python -m paperlib.datasets
	$(BIN)/python -m paperlib.studies

benchmarks: venv
	$(BIN)/python -m pip install --quiet --no-deps -r benchmarks/requirements.txt
	$(BIN)/python benchmarks/bench_identify.py
	$(BIN)/python benchmarks/bench_rls.py
	$(BIN)/python benchmarks/bench_whatif.py
	$(BIN)/python benchmarks/bench_robot.py
	$(BIN)/python benchmarks/bench_fleet.py
	$(BIN)/python benchmarks/bench_notebooks.py

clean:
	rm -rf figures build student .pytest_cache .ruff_cache .hypothesis
