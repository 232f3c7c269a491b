# Quick start: `make run` and `make test` work on a fresh clone with only Python 3.11.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: all venv build run test lint bench clean

all: build

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dev]'
	touch $(STAMP)

venv: $(STAMP)

build: $(STAMP)
	$(BIN)/harness build
	$(BIN)/python -m compileall -q harness fmus buildtools studies

# the default scenario: the paper's move under the force scheme with gravity feed-forward
run: build
	$(BIN)/harness run build/ssp/step_force_ff.ssp --plot build/ssp/step_force_ff.png

test: build
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: build
	for b in bench/*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf build
