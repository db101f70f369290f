# Two entry points: `make demo` (set up, then run the pipeline on the bundled sample logs) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: setup demo test test-fast lint bench recordings clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	bash scripts/demo.sh $(OUT)

# CI's command: lint and types first (seconds), then every test.
test: lint
	$(BIN)/python -m pytest -q

# The edit loop: the tests that train or run closed-loop trials are left out.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check workbench
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/simulate.py
	$(BIN)/python bench/ingest.py
	$(BIN)/python bench/train.py
	$(BIN)/python bench/adapt.py
	$(BIN)/python bench/costmap.py
	$(BIN)/python bench/plan.py
	$(BIN)/python bench/review.py
	$(BIN)/python bench/contention.py
	$(BIN)/python bench/determinism.py

recordings: $(STAMP)
	$(BIN)/python recordings/regenerate.py

clean:
	rm -rf $(VENV) out
