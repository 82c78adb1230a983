# gmpctl: one command to set up and run the demo, one to set up and test.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.gmpctl-installed
export MUJOCO_GL ?= egl

.PHONY: install demo test smoke test-all lint typecheck bench clean

$(STAMP): pyproject.toml constraints-ci.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c constraints-ci.txt -e '.[dev,render]'
	touch $(STAMP)

install: $(STAMP)  ## create .venv and install gmpctl with pinned dependencies

demo: $(STAMP)  ## run the pipeline on the shipped sample data
	PATH="$(CURDIR)/$(BIN):$$PATH" bash scripts/demo.sh

test: $(STAMP)  ## lint, type-check and run the default test suite
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy
	$(BIN)/pytest -q

smoke:  ## a fresh venv, plain `pip install .`, every stage once (what CI runs after `test`)
	bash .ci/smoke_plain_install.sh

test-all: $(STAMP)  ## the default suite plus the slow tests
	$(BIN)/pytest -q -m ''

lint: $(STAMP)
	$(BIN)/ruff check --fix src tests benchmarks
	$(BIN)/ruff format src tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)  ## benchmark scripts print their figures as JSON (a few minutes)
	$(BIN)/python benchmarks/motionlog_io.py
	$(BIN)/python benchmarks/retarget_throughput.py
	$(BIN)/python benchmarks/eval_metrics.py
	$(BIN)/python benchmarks/locomotion_env_throughput.py --store artifacts \
	  || echo "locomotion_env_throughput: needs a command artifact; run make demo first"

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
