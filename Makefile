# rwp: two entry points, `make reproduce` and `make test`. Both build their own
# virtual environment from pinned versions (requirements.lock) on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
export MPLCONFIGDIR := $(CURDIR)/.venv/mplconfig
export MATPLOTLIBRC := $(CURDIR)/matplotlibrc
export PYTHONHASHSEED := 0

.PHONY: reproduce test notebooks lint bench clean golden

$(STAMP): requirements.lock pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "rwp needs Python 3.11 or newer; run: make PYTHON=python3.11 ..." >&2; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(BIN)/rwp warm
	@touch $(STAMP)

reproduce: $(STAMP)
	$(BIN)/rwp reproduce --out results

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check rwp tests benchmarks notebooks
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_simulator.py

notebooks: $(STAMP)
	$(BIN)/jupytext --to ipynb notebooks/*.py
	@echo "Notebooks built in notebooks/. Open them with: $(BIN)/jupyter lab notebooks/ (pip install jupyterlab into $(VENV) first)"

golden: $(STAMP)
	$(BIN)/rwp check --out results --write-golden tests/golden/claims_golden.csv

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
