# Two commands do all the setup on a fresh machine:
#   make demo   the paper's scalar example (CSV + PNG in out/)
#   make test   the whole test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

# Debian packages: a C compiler (the C backend and the C FMUs) and the win64 cross-compiler
# (the C FMUs' Windows binary); installed when missing and apt-get can be used, else a note
DEBS := gcc gcc-mingw-w64-x86-64
.PHONY: demo test bench debs
debs:
	@command -v cc >/dev/null && command -v x86_64-w64-mingw32-gcc >/dev/null || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(DEBS) >/dev/null; } || \
	  echo "note: could not install $(DEBS); the C backend needs cc, the win64 build mingw"

demo: debs $(STAMP)
	$(BIN)/ptes demo --out out

test: debs $(STAMP)
	$(BIN)/python -m pytest -q tests

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_engine.py
