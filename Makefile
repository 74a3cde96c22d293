# The two commands of the README: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/demo

.PHONY: demo test test-quick mutation lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

demo: $(VENV)/.installed
	$(BIN)/carrier-landing demo --out $(OUT)

test: $(VENV)/.installed
	$(BIN)/ruff check src tests benchmarks tools
	$(BIN)/ruff format --check src tests benchmarks tools
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

test-quick: $(VENV)/.installed
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m "not slow"

# Mutation testing (not part of `make test`; hours for every module): MODULES=smc.py
mutation: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e ".[test,mutation]"
	$(BIN)/python tools/mutation.py $(MODULES)

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_environment.py

clean:
	rm -rf $(VENV) results .pytest_cache $${XDG_CACHE_HOME:-$$HOME/.cache}/carrier_landing
	find src -name "*.nbi" -delete -o -name "*.nbc" -delete
