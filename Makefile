PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
MISSION ?= missions/circle_c172p.toml

.PHONY: run test bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test,plot]'
	touch $@ $(VENV)/.installed

run: $(VENV)/.installed
	$(BIN)/formation run $(MISSION)

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/tracker_cost.py

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
