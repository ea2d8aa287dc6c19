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
# ARCHIVE=as-is: build the paper scale from its committed archive as it stands (every run it
# holds, nothing shaken, the scans it lacks left out; bridges.paper.experiment.archive_mode).
ifdef ARCHIVE
export BRIDGES_ARCHIVE := $(ARCHIVE)
endif
PYTEST_ARGS ?=

export NUMBA_CACHE_DIR := $(CURDIR)/.numba_cache
export BRIDGES_ROOT := $(CURDIR)

LIB := pyproject.toml $(shell find bridges -name '*.py' -o -name '*.csv')
NOTEBOOKS := $(wildcard notebooks/*.py)
NAMES := $(notdir $(basename $(NOTEBOOKS)))
REPORTS := $(NAMES:%=reports/%.html)
# The results notebook reads the headline numbers every other report records.
OTHER_REPORTS := $(filter-out reports/results.html,$(REPORTS))

.PHONY: help test test-all figures bench lint clean distclean

help:
	@echo "make figures   set up .venv, run every figure notebook ($(SCALE) scale) -> figures/, reports/"
	@echo "               SCALE=paper: from the committed data; ARCHIVE=as-is: shake nothing"
	@echo "make test      set up .venv, run the fast tests"
	@echo "make test-all  the fast and the slow tests"
	@echo "make bench     speed and memory figures, side by side with a baseline"
	@echo "make lint      ruff"
	@echo "make clean     remove generated outputs (distclean: also .venv)"

# ------------------------------------------------------------------ environment
$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

# One stamp per extra; each is redone when pyproject.toml changes. `bridges warm` compiles the
# numba kernels into NUMBA_CACHE_DIR, so that no test or notebook waits for them (the first
# install compiles, minutes; later ones load the cache, seconds).
$(VENV)/.installed-%: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[$*]'
	$(BIN)/bridges warm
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
figures: $(REPORTS) reports/index.html paper/results.md

build/%.ipynb: notebooks/%.py $(VENV)/.installed-notebooks
	@mkdir -p build
	$(BIN)/jupytext --quiet --to ipynb --set-kernel python3 -o $@ $<

# Papermill writes a .partial file that is renamed only on success: a failed run leaves
# nothing that Make could take for an up-to-date report.
run_notebook = mkdir -p reports figures && \
	$(BIN)/papermill -k python3 --cwd . --no-progress-bar --log-level WARNING \
	    -f params/$(SCALE)/$(1).yaml build/$(1).ipynb reports/$(1).partial.ipynb && \
	mv reports/$(1).partial.ipynb reports/$(1).ipynb
reports/%.ipynb: build/%.ipynb params/$(SCALE)/%.yaml $(LIB)
	$(call run_notebook,$*)

# The results table runs after every other report (it reads their headline CSVs) and
# writes paper/results.md and .csv: declared outputs, touched after the notebook so that they
# are newer than it and a second make finds everything up to date.
reports/results.ipynb paper/results.md paper/results.csv &: build/results.ipynb \
	    params/$(SCALE)/results.yaml paper/reference_values.toml $(LIB) \
	    $(wildcard paper/fidelity_effects.csv paper/alpha_vs_z.csv) $(OTHER_REPORTS:.html=.ipynb)
	$(call run_notebook,results)
	touch paper/results.md paper/results.csv

reports/%.html: reports/%.ipynb
	$(BIN)/jupyter nbconvert --log-level WARN --to html --output-dir reports $<

# Every report with a thumbnail of its main figure and its headline numbers.
reports/index.html: $(REPORTS) paper/results.md $(LIB)
	$(BIN)/python -c 'from bridges.paper import write_index; write_index()'

# ------------------------------------------------------------------------ clean
clean:
	rm -rf build reports figures .numba_cache .pytest_cache .hypothesis .ruff_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) *.egg-info
