# bridges: the two commands a fresh machine needs are `make figures` and `make test`.
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.SECONDARY:
.DEFAULT_GOAL := help
MAKEFLAGS += --no-builtin-rules

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Parameter scale of the figure notebooks: quick (default, minutes) or paper.
SCALE ?= quick
PYTEST_ARGS ?=

export NUMBA_CACHE_DIR := $(CURDIR)/.numba_cache
export BRIDGES_ROOT := $(CURDIR)

LIB := pyproject.toml $(shell find bridges -name '*.py' -o -name '*.csv')
NOTEBOOKS := $(wildcard notebooks/*.py)
NAMES := $(notdir $(basename $(NOTEBOOKS)))
REPORTS := $(NAMES:%=reports/%.html)

.PHONY: help test test-all figures bench lint clean distclean

help:
	@echo "make figures   set up .venv, run every figure notebook ($(SCALE) scale) -> figures/, reports/"
	@echo "make test      set up .venv, run the fast tests"
	@echo "make test-all  the fast and the slow tests"
	@echo "make bench     speed and memory figures, side by side with a baseline"
	@echo "make lint      ruff"
	@echo "make clean     remove generated outputs (distclean: also .venv)"

# ------------------------------------------------------------------ environment
$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

# One stamp per extra; each is redone when pyproject.toml changes.
$(VENV)/.installed-%: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[$*]'
	touch $@

# ------------------------------------------------------------------------ tests
test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -m "not slow" $(PYTEST_ARGS)

test-all: $(VENV)/.installed-test
	$(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(VENV)/.installed-test
	$(BIN)/python benchmarks/run.py

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check bridges tests benchmarks notebooks

# ---------------------------------------------------------------------- figures
figures: $(REPORTS)

build/%.ipynb: notebooks/%.py $(VENV)/.installed-notebooks
	@mkdir -p build
	$(BIN)/jupytext --quiet --to ipynb --set-kernel python3 -o $@ $<

# Papermill writes a .partial file that is renamed only on success: a failed run leaves
# nothing that Make could take for an up-to-date report.
reports/%.ipynb: build/%.ipynb params/$(SCALE)/%.yaml $(LIB)
	@mkdir -p reports figures
	$(BIN)/papermill -k python3 --cwd . --no-progress-bar --log-level WARNING \
	    -f params/$(SCALE)/$*.yaml $< reports/$*.partial.ipynb
	mv reports/$*.partial.ipynb $@

reports/%.html: reports/%.ipynb
	$(BIN)/jupyter nbconvert --log-level WARN --to html --output-dir reports $<

# ------------------------------------------------------------------------ clean
clean:
	rm -rf build reports figures .numba_cache .pytest_cache .hypothesis .ruff_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) *.egg-info
