# rwp: two entry points, `make reproduce` and `make test`. Both build their own
# virtual environment from pinned versions (requirements.lock) on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
export MPLCONFIGDIR := $(CURDIR)/.venv/mplconfig
export MATPLOTLIBRC := $(CURDIR)/matplotlibrc
export PYTHONHASHSEED := 0

.PHONY: reproduce test notebooks lint bench clean golden check lab lock

# The install says what it does before each step and pip shows its own progress (a line per
# package, a bar on a terminal): the pinned environment is about 1.5 GB, so the first use
# takes minutes (about 4 on a 2-core machine with an empty pip cache, measured earlier).
PINNED := $(shell grep -c '^[A-Za-z0-9_.-]*==' requirements.lock 2>/dev/null)
$(STAMP): requirements.lock pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "rwp needs Python 3.11 or newer; run: make PYTHON=python3.11 ..." >&2; exit 1; }
	@echo "make: [1/3] creating the virtual environment $(VENV)/ (first use, or requirements.lock changed) ..."
	$(PYTHON) -m venv $(VENV)
	@echo "make: [2/3] installing the $(PINNED) pinned packages of requirements.lock (about 1.5 GB): a few minutes, about 4 with an empty pip cache ..."
	$(BIN)/python -m pip install --disable-pip-version-check --progress-bar on --require-hashes -r requirements.lock
	@echo "make: [3/3] installing rwp itself (editable, a few seconds) ..."
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)
	@echo "make: environment ready; the first run compiles each control law's driver when first needed (about a minute in all, once)"

reproduce: $(STAMP)
	$(BIN)/rwp reproduce --out results

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check rwp tests benchmarks notebooks
	$(BIN)/mypy

# Speed records (benchmarks/README.md): the machine's limits, the simulators (rates at 1 to
# 1e6 runs against the plain numpy loop, latency, memory, reproduce time), result writing at
# 1e5 runs and the Dask crossover; each prints its figures with the load average.
bench: $(STAMP)
	$(BIN)/python benchmarks/bench_ceiling.py
	$(BIN)/python benchmarks/bench_simulator.py
	$(BIN)/python benchmarks/bench_outputs.py --dask

# Notebooks are jupytext pairs (notebooks/jupytext.toml). sync_pairs.py takes the cells from
# the file whose cells changed since the last sync (.py or .ipynb), keeps the outputs of the
# .ipynb, and refuses in one line naming both files when both changed: no edit is lost.
# KEEP=py or KEEP=ipynb settles such a pair (the other's cells replaced).
KEEP ?=
notebooks: $(STAMP)
	$(BIN)/python notebooks/sync_pairs.py $(if $(KEEP),--keep $(KEEP)) notebooks/[0-9][0-9]_*.py
	@echo "Notebooks in step in notebooks/ (.py source, .ipynb with outputs). Open them with: make lab"

# Mutation run of the judging code (tools/mutate.py: each module's mutants against its own
# tests; minutes per module, so not part of `make test`). Writes tools/mutation/<module>.json
# and tools/MUTATION.md. MUTATE_ARGS picks modules or a sample, e.g.
# make mutate MUTATE_ARGS="--every 3 rwp/claims/evaluate.py".
.PHONY: mutate
MUTATE_ARGS ?=
mutate: $(STAMP)
	$(BIN)/python tools/mutate.py $(MUTATE_ARGS)

golden: $(STAMP)
	$(BIN)/rwp check --out results --update-expected

# The claims gate run by CI: exit 1 names each flipped claim or stale experiment.
CHECK_JUNIT ?= build/claims-junit.xml
check: $(STAMP)
	@mkdir -p $(dir $(CHECK_JUNIT))
	$(BIN)/rwp check --out results --junit-xml $(CHECK_JUNIT)

# JupyterLab refuses to start as root unless told; containers often run as root, so
# --allow-root is passed only when the user id is 0. LAB_ARGS adds options (e.g. --ip=0.0.0.0
# --no-browser to reach a container's lab from its host).
LAB_UID  ?= $(shell id -u)
LAB_ARGS ?=
LAB_FLAGS = $(if $(filter 0,$(LAB_UID)),--allow-root) $(LAB_ARGS)
# The port LAB_ARGS asks for (--port N, --port=N, --ServerApp.port ...), else JupyterLab's 8888;
# it takes the next free one if that is in use, so its own URL line is the one to open.
LAB_PORT = $(or $(shell echo ' $(LAB_ARGS) ' | sed -nE 's/.* --(ServerApp\.)?port[= ]+([0-9]+) .*/\2/p'),8888)
lab: notebooks
	@echo "Starting JupyterLab on notebooks/; open the http://...:$(LAB_PORT)/lab?token=... URL it prints below (the next free port if $(LAB_PORT) is taken; Ctrl-C stops it)."
	$(BIN)/jupyter lab notebooks/ $(strip $(LAB_FLAGS))

# Recompile requirements.lock (exact versions and hashes) from requirements.in, keeping the
# versions of the current lock where requirements.in allows; uv runs from a throwaway venv.
# --universal: the hashes of every wheel of each pinned version (any CPython 3.11+, any
# platform), so the same lock installs on 3.11, 3.12 and 3.13; platform-only packages get
# environment markers.
lock:
	$(PYTHON) -m venv /tmp/rwp-lock-venv
	/tmp/rwp-lock-venv/bin/python -m pip install --quiet uv
	grep -E '^[A-Za-z0-9_.-]+==' requirements.lock | sed 's/ .*//; s/;.*//' > /tmp/rwp-lock-pins.txt
	/tmp/rwp-lock-venv/bin/uv pip compile requirements.in -c /tmp/rwp-lock-pins.txt \
	  --generate-hashes --universal --python-version 3.11.7 --index-strategy unsafe-best-match \
	  --no-header -o /tmp/rwp-lock-new.txt
	{ echo '# Compiled by uv from requirements.in: see the Makefile lock target.'; \
	  sed 's|-c /tmp/rwp-lock-pins.txt|-c the versions of the previous lock|' /tmp/rwp-lock-new.txt; } \
	  > requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
