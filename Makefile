# jigless — the two commands of the quick start are `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl
TEST_WORKERS ?= 2

.PHONY: demo test browser lint type format check clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP)

## Set up and run the main job on the bundled sample product (20 trials, displacement on).
demo: $(STAMP)
	$(VENV)/bin/jigless assemble --trials 20 --seed 0 --workers 2 --out runs/demo

## Set up, lint, type-check and run the whole test suite on TEST_WORKERS processes (pytest-xdist; pytest exits
## 5, a failure, when it collects no test).
test: $(STAMP) browser
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/lint-imports
	$(VENV)/bin/mypy
	$(PY) -m pytest -q -n $(TEST_WORKERS)

## Lint: ruff, the formatting, and the one-way import layers (import-linter's contract in pyproject.toml).
## Debian's Chromium for the report's headless-browser test; where it cannot be installed (no root, no
## apt), the test is skipped with a message saying so.
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  { timeout 240 apt-get install -y -q --no-install-recommends chromium >/dev/null 2>&1 || \
	    { timeout 120 apt-get update -q >/dev/null 2>&1 && \
	      timeout 240 apt-get install -y -q --no-install-recommends chromium >/dev/null 2>&1; }; }; } || \
	  echo "note: no Chromium (Debian package chromium): the report's browser test will be skipped"

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests
	$(VENV)/bin/ruff format --check src tests
	$(VENV)/bin/lint-imports

type: $(STAMP)
	$(VENV)/bin/mypy

format: $(STAMP)
	$(VENV)/bin/ruff format src tests
	$(VENV)/bin/ruff check --fix src tests

check: lint type test

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
