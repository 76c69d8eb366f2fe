# liegeo — every target works on a fresh machine that has only python3.
#
# One source of truth: pyproject.toml declares the dependencies (core and the
# extras "notebooks", "docs", "assignments", "test", "bench") and the minimum Python;
# requirements.lock pins the exact versions of core + notebooks + test (which includes
# docs and assignments: the suite builds the site and grades the homework) for that
# Python, and
# requirements-lab.lock is the subset of its lines that core + notebooks need
# (what `make lab` installs: no test tools). tests/test_environment_files.py
# checks every other file (this one, environment.yml, binder/, README) against them.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# MIN_PYTHON must equal pyproject.toml's requires-python (tested).
MIN_PYTHON := 3.11
LAB    := $(VENV)/.installed-lab
STAMP  := $(VENV)/.installed
PIP    := $(BIN)/python -m pip install --quiet --disable-pip-version-check

.PHONY: lab test docs demo lint lock lab-lock clean assignments grade grade-needs-submissions

# The course's packages (core + notebooks) and liegeo itself, editable. "compat": the
# clone's folder on sys.path (a .pth), not setuptools' import hook, which Python consults
# after the current folder: run from the clone's parent, whose liegeo/ (the clone, no
# __init__.py) became an empty namespace package and `python -m liegeo` failed.
$(LAB): requirements-lab.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -c 'import sys; sys.exit(sys.version_info < ($(subst .,$(comma) ,$(MIN_PYTHON))))' || \
	  { echo "liegeo: requirements.lock is resolved for Python >= $(MIN_PYTHON); $(PYTHON) is older." \
	         "Run 'make PYTHON=python$(MIN_PYTHON) ...' or use the conda route (README)." >&2; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) -r requirements-lab.lock
	$(PIP) --no-deps --config-settings editable_mode=compat -e .
	@touch $@

# Everything `make test` needs: the lab set plus the test tools (the whole lock).
$(STAMP): $(LAB) requirements.lock
	$(PIP) -r requirements.lock
	@touch $@

comma := ,

## make lab: set up and open the course in JupyterLab (no test tools installed)
lab: $(LAB)
	@scripts/system-deps.sh gl
	$(BIN)/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root) --ServerApp.root_dir=. \
	  notebooks/00_start_here.ipynb

## make test: set up and run the whole suite, lint included. One BLAS thread: the tests'
## tiny LAPACK calls ran up to 100x slower with OpenBLAS's thread pool on a busy 2-core box.
test: $(STAMP)
	@REQUIRED=1 scripts/system-deps.sh gl browser
	@command -v npm >/dev/null || REQUIRED=1 scripts/system-deps.sh npm
	$(BIN)/ruff check .
	$(BIN)/python tests/check_notebooks_clean.py
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest

## make docs: the site — README, the course executed in fast mode, solutions, API, command
## line, docs/*.md — into docs/_build/html/ (open index.html). Notebook outputs are cached in
## docs/_build/.jupyter_cache: a rebuild executes only the notebooks that changed. MathJax
## comes from the npm registry into the site itself (no page loads anything from elsewhere).
docs: $(STAMP)
	@scripts/system-deps.sh gl
	@command -v npm >/dev/null || REQUIRED=1 scripts/system-deps.sh npm
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m sphinx -b html -c docs/site -E -n -W --keep-going \
	  . docs/_build/html
	@echo "liegeo: the site is docs/_build/html/index.html"

## make demo: the headless main job; figures go to demo-output/
demo: $(LAB)
	@scripts/system-deps.sh gl
	$(BIN)/python -m liegeo demo

## make assignments: build the homework with otter-grader (pyproject's "assignments" extra):
## from the instructor notebooks assignments/source/*.ipynb, $(ASSIGNMENTS)/release/ (starters,
## no solutions: hand these out), $(ASSIGNMENTS)/solutions/ and $(ASSIGNMENTS)/autograder/*.zip
## (hidden tests included). None of the three is committed: they are built from the sources.
ASSIGNMENTS ?= assignments
ASSIGNMENT_SOURCES := $(wildcard assignments/source/*.ipynb)
AUTOGRADERS := $(ASSIGNMENTS)/autograder/.built
assignments: $(AUTOGRADERS)

$(AUTOGRADERS): $(STAMP) $(ASSIGNMENT_SOURCES) scripts/assignments.py
	$(BIN)/python scripts/assignments.py build --out $(ASSIGNMENTS)
	@touch $@

## make grade SUBMISSIONS=DIR: grade every notebook in DIR locally (otter run, no container);
## writes $(ASSIGNMENTS)/grades.csv (notebook, question, score, max)
grade: grade-needs-submissions $(AUTOGRADERS)
	OPENBLAS_NUM_THREADS=1 $(BIN)/python scripts/assignments.py grade $(SUBMISSIONS) --out $(ASSIGNMENTS)

grade-needs-submissions:
	@test -n "$(SUBMISSIONS)" || { echo "usage: make grade SUBMISSIONS=DIR" >&2; exit 2; }
	@test -d "$(SUBMISSIONS)" || { echo "make grade: no folder $(SUBMISSIONS)" >&2; exit 2; }

lint: $(STAMP)
	$(BIN)/ruff check .

## make lock: re-resolve requirements.lock from pyproject.toml (needs PyPI), then the lab subset
lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip
	.lock-venv/bin/python -m pip install --quiet ".[notebooks,test]"
	.lock-venv/bin/python -m pip freeze --exclude liegeo > requirements.lock
	.lock-venv/bin/python scripts/lab_lock.py > requirements-lab.lock
	rm -rf .lock-venv

## make lab-lock: rewrite requirements-lab.lock from requirements.lock (offline; after appending pins)
lab-lock: $(STAMP)
	$(BIN)/python scripts/lab_lock.py > requirements-lab.lock.new
	mv requirements-lab.lock.new requirements-lab.lock

clean:
	rm -rf $(VENV) demo-output .pytest_cache .hypothesis docs/_build docs/site/api
