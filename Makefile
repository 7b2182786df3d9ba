# Every target bootstraps its own virtual environment in .venv at the repository root.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo study test test-fast docs bench benchmark-cards lint format clean venv

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dask,gym,docs,analysis]"
	touch $(STAMP)

venv: $(STAMP)

# The quick demo: every registered controller on the first 20 s of the default task (the
# sine's rise to 30 deg and its turn), side by side with a comparison video; prints the
# report's path. Its videos are the size of a panel of the comparison grid (a grid of 10
# is 4 panels of 320 px across) at 15 frames a second: a third of the default's rendering
# (8 against 15 ms a frame in `knee-testbed bench --only render`, 15 against 25 frames).
demo: $(STAMP)
	$(BIN)/knee-testbed compare --controllers all --duration 20 --video-size 320x240 --fps 15 --run-plots --out renders/demo

# The full study: every registered controller on the default 100 s task (thesis sec. 4.4).
study: $(STAMP)
	$(BIN)/knee-testbed compare --controllers all --out renders/study

test: $(STAMP)
	$(BIN)/ruff check knee_testbed controllers tests examples
	$(BIN)/ruff format --check knee_testbed controllers tests examples
	$(MAKE) --no-print-directory docs
	$(BIN)/python -m pytest -q -n auto  # one process per core (xdist): 5 min on 2 cores, 6 min with the install (fresh clone, 2026-12-24)

# The edit loop: the unit-level tests only (no console processes, long simulations or pools).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n auto -m "not slow"

# The API reference and the guides, as HTML in docs/_build/html; any warning (a public
# function without its Parameters or Returns section, a broken reference) fails it.
docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -q -b html docs docs/_build/html

# Every benchmark, in CPU time against the bare mj_step replay (docs/plant.md, docs/scale.md):
# 9 to 12 min on the 2 cores at a load average of 1 to 8 (24 min at 8 to 16); the control
# step and the laws alone: knee-testbed bench --only physics,laws (75 s).
bench: $(STAMP)
	$(BIN)/knee-testbed bench

# Every registered law's card on the benchmark's suite v1 (renders/benchmark/<law>/) and the
# leaderboard in docs/benchmark.md, of the cards there that are current (the PPO card, made
# by examples/train_ppo.py, is ranked while its baselines are this run's). Resumable: run
# again, it runs only the cells without a row in renders/benchmark-cells/ (docs/benchmark.md).
benchmark-cards: $(STAMP)
	$(BIN)/knee-testbed benchmark --controller all --suite v1 --out renders/benchmark --leaderboard docs/benchmark.md

lint: $(STAMP)
	$(BIN)/ruff check knee_testbed controllers tests examples

format: $(STAMP)
	$(BIN)/ruff format knee_testbed controllers tests examples
	$(BIN)/ruff check --fix knee_testbed controllers tests examples

clean:
	rm -rf $(VENV) build *.egg-info docs/_build docs/_autosummary
