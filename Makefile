PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
MISSION ?= missions/circle_skywalker.toml
# Everything: the guidance alone is `pip install formation`, the simulator its `sim` extra.
SIM := sim

.PHONY: run test lint format bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[$(SIM)]'
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[$(SIM),test,plot,campaign]'
	touch $@ $(VENV)/.installed

# mypy follows the benchmarks into the tests' support code and the plot extra, so the
# linters need the test and plot extras beside them.
$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[$(SIM),test,plot,dev,campaign]'
	touch $@ $(VENV)/.installed-test $(VENV)/.installed

run: $(VENV)/.installed
	$(BIN)/formation run $(MISSION)

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

# Every checker runs, so one pass shows every finding: ruff (PLC0415 included), mypy, and the
# import contracts of pyproject.toml (docs/architecture.md).
lint: $(VENV)/.installed-dev
	status=0; $(BIN)/ruff check . || status=1; $(BIN)/mypy || status=1; \
	$(BIN)/lint-imports --no-cache || status=1; exit $$status

# Sorts imports only: the code is laid out by hand, not by a formatter.
format: $(VENV)/.installed-dev
	$(BIN)/ruff check --select I --fix .

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/tracker_cost.py

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis .mypy_cache .ruff_cache
