# Two commands do all the setup on a fresh machine:
#   make demo   the paper's scalar example (CSV + PNG in out/)
#   make test   the whole test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# pytest-xdist workers of make test (CI has 2 cores); 0: one process, the tests in file order
TEST_WORKERS ?= 2

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

# Debian packages: system-packages.txt lists each with what it is for (one a line: add new
# ones there); .ci/system-packages installs the missing ones as root with apt-get, saying
# which and why, else names them
.PHONY: demo test bench debs debs-demo dist doc-tables
debs-demo:
	@sh .ci/system-packages demo
debs:
	@sh .ci/system-packages test

demo: debs-demo $(STAMP)
	$(BIN)/ptes demo --out out

test: debs $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup --durations=15 tests

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_engine.py

# the release: the sdist (the whole checkout) and the wheel built from it, in dist/
dist: $(STAMP)
	$(BIN)/python -m build --outdir dist .

# regenerate the generated tables of docs/parameters.md (a test checks they are current)
doc-tables: $(STAMP)
	$(BIN)/python tools/doc_tables.py --write
