# make demo: the main job on the default scene; make test: the test suite.
# Each creates .venv on a fresh machine and installs warpanim into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test bench install

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# build/ is removed first: setuptools reuses build/lib, which keeps files deleted from the tree
install: $(BIN)/python
	rm -rf build
	$(BIN)/python -m pip install -q --disable-pip-version-check ".[test]"

demo: install
	$(BIN)/warpanim demo

test: install
	$(BIN)/pytest

bench: install
	$(BIN)/python benchmarks/dynamics.py
