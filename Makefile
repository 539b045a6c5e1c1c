# The README quickstart: `make demo` (set up and run the main job), `make test` (set up and test).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo scripted test lint bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev,ray]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/codesign optimize VPush --method mtbo --budget 30 --out out/demo --resume

scripted: $(STAMP)
	$(BIN)/codesign demo --out out/scripted

# Two pytest workers on the 2-core VM; --dist loadfile keeps each test file in one
# worker, so a module's fixtures (the runner's smoke tree, the notebooks' shared smoke
# root) are built once, in order; --no-loadscope-reorder keeps the file order that
# tests/conftest.py sets (the longest files first, on different workers).
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder

lint: $(STAMP)
	$(BIN)/ruff check codesign tests benchmarks scripts
	$(BIN)/ruff format --check codesign tests benchmarks scripts
	$(BIN)/mypy codesign

bench: $(STAMP)
	$(BIN)/python benchmarks/env_steps.py

clean:
	rm -rf $(VENV) out .pytest_cache
