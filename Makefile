# Two commands do all the set-up on a fresh machine:
#   make demo   create .venv, install acp, run `acp demo`
#   make test   create .venv, install acp with the dev/eval/train/ray extras, run lint + type checks + tests
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
PIP_INSTALL := $(PIP) install --quiet -c constraints.txt
export SDL_VIDEODRIVER ?= dummy
export SDL_AUDIODRIVER ?= dummy
export MPLBACKEND ?= Agg

.PHONY: demo test lint pytest bench install install-dev clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

$(VENV)/.installed: $(VENV)/bin/python pyproject.toml constraints.txt
	$(PIP_INSTALL) -e .
	touch $@

$(VENV)/.installed-dev: $(VENV)/.installed
	$(PIP_INSTALL) torch==2.13.0
	$(PIP_INSTALL) -e ".[dev,eval,train,ray]"
	touch $@

install: $(VENV)/.installed
install-dev: $(VENV)/.installed-dev

demo: install
	$(VENV)/bin/acp demo

test: install-dev lint pytest

lint: install-dev
	$(VENV)/bin/ruff check acp_env acp_eval acp_bench baselines train tests
	$(VENV)/bin/ruff format --check acp_env acp_eval acp_bench baselines train tests
	$(VENV)/bin/mypy

pytest: install-dev
	$(PY) -m pytest -q

bench: install-dev
	$(VENV)/bin/acp bench --out BENCHMARKS.json

clean:
	rm -rf $(VENV) build dist .pytest_cache .mypy_cache .ruff_cache
