# Every target bootstraps its own virtual environment in .venv at the repository root.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test test-fast docs bench lint format clean venv

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dask,gym,docs,analysis]"
	touch $(STAMP)

venv: $(STAMP)

# Every registered controller on the default task, side by side; prints the report's path.
demo: $(STAMP)
	$(BIN)/knee-testbed compare --controllers all --out renders/demo

test: $(STAMP)
	$(BIN)/ruff check knee_testbed controllers tests examples
	$(BIN)/ruff format --check knee_testbed controllers tests examples
	$(MAKE) --no-print-directory docs
	$(BIN)/python -m pytest -q -n auto  # one process per core (xdist): about 10 min on 2 cores from a fresh clone (2026-12-17)

# The edit loop: the unit-level tests only (no console processes, long simulations or pools).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n auto -m "not slow"

# The API reference and the guides, as HTML in docs/_build/html; any warning (a public
# function without its Parameters or Returns section, a broken reference) fails it.
docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -q -b html docs docs/_build/html

bench: $(STAMP)
	$(BIN)/knee-testbed bench

lint: $(STAMP)
	$(BIN)/ruff check knee_testbed controllers tests examples

format: $(STAMP)
	$(BIN)/ruff format knee_testbed controllers tests examples
	$(BIN)/ruff check --fix knee_testbed controllers tests examples

clean:
	rm -rf $(VENV) build *.egg-info docs/_build docs/_autosummary
