# The two set-up commands: `make demo` and `make test`. Both work on a fresh
# machine with only Python (>= 3.11) and make: they create .venv when it is
# missing and install what they need into it.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-test
OUT ?= demo-output

.PHONY: demo test lint typecheck unit bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-bench: pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	touch $@

demo: $(STAMP)
	$(BIN)/vrteach demo --out $(OUT)

test: lint typecheck unit

lint: $(STAMP)
	$(BIN)/ruff check vrteach tests benchmarks
	$(BIN)/ruff format --check vrteach tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy --strict vrteach

unit: $(STAMP)
	$(BIN)/python -m pytest

bench: $(VENV)/.installed-bench
	$(BIN)/python -m benchmarks.run

clean:
	rm -rf $(VENV) $(OUT) build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache
