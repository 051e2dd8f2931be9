# Two entry points: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The CPU build of torch that lies on this kind of machine's disk; a bare
# `torch` requirement would pull a multi-GB CUDA build. Override if needed.
TORCH_SPEC ?= torch==2.13.0
# Data sets: the checkout's sibling shared/data when present (as in CI), else
# whatever GROUPNAV_DATA says, else ./data.
GROUPNAV_DATA ?= $(firstword $(wildcard $(CURDIR)/../shared/data) $(CURDIR)/data)
export GROUPNAV_DATA

.PHONY: demo test install clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e ".[dev]"
	$(PY) -m groupnav.warmup  # compile the numba kernels once (cached on disk)
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/groupnav demo

# The layers and their one-way imports (import-linter), lint and format (ruff), types (mypy),
# then the tests.
test: $(STAMP)
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/ruff check src tests scripts examples benchmarks experiments
	$(VENV)/bin/ruff format --check src tests scripts examples benchmarks experiments
	$(VENV)/bin/mypy
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
