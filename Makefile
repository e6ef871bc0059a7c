# fixedtime: set up, reproduce, test. Needs only python3 (3.11+), pip and make.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.installed-bench

.PHONY: setup reproduce test test-slow lint bench bench-docs lock clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[test]"
	touch $(STAMP)

## the main job: reproduce every paper into ./results
reproduce: setup
	$(BIN)/fixedtime reproduce all --out results

lint: setup
	$(BIN)/ruff check src tests benchmarks docs
	$(BIN)/ruff format --check src tests benchmarks docs

## lint, then the default test suite (heavier checks are marked slow), one process a core
## (pytest-xdist; a file's tests stay in one process, so its module fixtures run once)
test: lint
	$(BIN)/python -m pytest -n auto --dist loadfile

## the slow checks, one process a core: by file (a reproduction's module fixture runs once),
## then the contract cases of test_scenarios.py, independent, case by case. In two runs: one
## long process compiling ~100 programs segfaulted inside XLA (each part passes alone)
test-slow: setup
	$(BIN)/python -m pytest -m slow -n auto --dist loadfile --ignore=tests/test_scenarios.py; \
	  rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]
	$(BIN)/python -m pytest -m slow -n auto --dist load tests/test_scenarios.py; \
	  rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]

## the bench extra: the peers of benchmarks/bench_peers.py (python-control, numba, OpenSMC)
$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[test,bench]"
	touch $(BENCH_STAMP)

## every benchmark (each writes benchmarks/results/<name>.json; bench_reproduce.py alone runs
## `reproduce all` three times), then docs/benchmarks.md and the README's times from those files
bench: $(BENCH_STAMP)
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done
	$(MAKE) bench-docs

## docs/benchmarks.md and the README's times from benchmarks/results/, without measuring
bench-docs:
	$(PY) benchmarks/render.py

## pins the test and bench extras together
lock: $(BENCH_STAMP)
	{ echo "# Pinned versions of a known-good install (pip freeze)."; \
	  $(BIN)/python -m pip freeze --exclude-editable | grep -v '^fixedtime'; } > constraints.txt

clean:
	rm -rf $(VENV) results .pytest_cache
