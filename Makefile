# liegeo — every target works on a fresh machine that has only python3.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: lab test demo lint lock clean

$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "liegeo: requirements.lock is resolved for Python >= 3.11; $(PYTHON) is older." \
	         "Run 'make PYTHON=python3.11 ...' or use the conda route (README)." >&2; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
	@touch $@

## make lab: set up and open the course in JupyterLab
lab: $(STAMP)
	@scripts/system-deps.sh gl
	$(BIN)/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root) notebooks/

## make test: set up and run the whole suite, lint included
test: $(STAMP)
	@REQUIRED=1 scripts/system-deps.sh gl browser
	$(BIN)/ruff check .
	$(BIN)/python tests/check_notebooks_clean.py
	$(BIN)/python -m pytest

## make demo: the headless main job; figures go to demo-output/
demo: $(STAMP)
	@scripts/system-deps.sh gl
	$(BIN)/python -m liegeo demo

lint: $(STAMP)
	$(BIN)/ruff check .

## make lock: re-resolve requirements.lock from pyproject.toml (needs PyPI)
lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip
	.lock-venv/bin/python -m pip install --quiet ".[notebooks,test]"
	.lock-venv/bin/python -m pip freeze --exclude liegeo > requirements.lock
	rm -rf .lock-venv

clean:
	rm -rf $(VENV) demo-output .pytest_cache .hypothesis
