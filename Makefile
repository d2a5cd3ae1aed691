# Two commands do all the set-up on a fresh machine:
#   make demo   create .venv, install acp, run `acp demo`
#   make test   create .venv, install acp with the dev/eval/train/ray/integrations extras, run lint +
#               type checks + tests
# pip's output goes to $(VENV)/pip.log; when an install fails, its end is printed (the resolver's
# reasons included) and make stops.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
PIP_LOG := $(VENV)/pip.log
DEV_EXTRAS := dev,eval,train,ray,integrations
# $(call pip_install,ARGS): pip install -c constraints.txt ARGS, logged; the log's end on failure
pip_install = echo "pip install -c constraints.txt $(1)" && \
	$(PIP) install -c constraints.txt $(1) >> $(PIP_LOG) 2>&1 || \
	{ echo "pip install failed; the end of $(PIP_LOG):"; grep -v '^WARNING: Location' $(PIP_LOG) | tail -40; exit 1; }
export SDL_VIDEODRIVER ?= dummy
export SDL_AUDIODRIVER ?= dummy
export MPLBACKEND ?= Agg

.PHONY: demo test test-minimums lint pytest bench install install-dev clean

$(VENV)/bin/python:
	$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11) and "acp needs Python >= 3.11, $(PYTHON) is " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	@$(call pip_install,--upgrade pip)

$(VENV)/.installed: $(VENV)/bin/python pyproject.toml constraints.txt
	@$(call pip_install,-e .)
	touch $@

# torch first, alone: the pinned CPU build, so that no extra's resolution pulls another torch
$(VENV)/.installed-dev: $(VENV)/.installed
	@$(call pip_install,torch==2.13.0)
	@$(call pip_install,-e ".[$(DEV_EXTRAS)]")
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

# ACP_REQUIRE_INTEGRATIONS=1: a library of the integrations extra that is missing fails its tests.
# The tests run in $(TEST_WORKERS) processes (pytest-xdist), each test file in one of them (tests of
# a file share module fixtures); the first compiles every numba kernel in parallel (tests/conftest.py).
TEST_WORKERS ?= 2
pytest: install-dev
	ACP_REQUIRE_INTEGRATIONS=1 ACP_TEST_HARD_EXIT=1 PYTHONFAULTHANDLER=1 $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

# The oldest versions pyproject.toml allows ("numpy>=1.26.4" -> numpy==1.26.4), in their own venv,
# without constraints.txt: the env and baseline tests must pass there too. The Python files only
# (no pip-installed package is needed to read pyproject.toml: tomllib is in the standard library).
MIN_VENV ?= .venv-min
MINIMUMS = $(shell $(PYTHON) -c 'import tomllib; deps = tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]; print(" ".join(d.split(",")[0].replace(">=", "==") for d in deps))')
test-minimums:
	$(PYTHON) -m venv $(MIN_VENV)
	$(MIN_VENV)/bin/python -m pip install $(MINIMUMS) pytest hypothesis mpe2==1.1.1 cloudpickle -e .
	$(MIN_VENV)/bin/python -m pytest -q tests/acp_env tests/baselines --deselect tests/acp_env/test_packaging.py

bench: install-dev
	$(VENV)/bin/acp bench --out BENCHMARKS.json

clean:
	rm -rf $(VENV) $(MIN_VENV) build dist .pytest_cache .mypy_cache .ruff_cache
