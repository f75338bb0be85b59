# Two entry points for a fresh machine: `make book` and `make test`.
# Both create .venv when missing and install what they need into it.

PYTHON ?= python3
VENV ?= .venv
# Override to pick a build of torch, e.g. TORCH_SPEC=torch==2.13.0 for a local CPU wheel or
# `make test TORCH_SPEC="torch --index-url https://download.pytorch.org/whl/cpu"` on a laptop.
TORCH_SPEC ?= torch>=2.2
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Trained models shared between the notebooks of one build live here (keyed by config + code).
export RIA_CACHE_DIR ?= $(CURDIR)/.ria_cache

export PYDEVD_DISABLE_FILE_VALIDATION := 1
NBMAKE_TIMEOUT ?= 900
BOOK_FLAGS := -W -n --keep-going
# The book's shared models are trained this many at a time before the notebooks run.
BOOK_JOBS ?= 2
# The exercises' solution cells run only with RIA_SOLUTIONS=1 (ria_core.exercises): the
# notebooks, book-smoke and book targets set it, so CI and the built book check and show them;
# a reader's Run All leaves the exercises to the reader.

.PHONY: install test lint unit pairs notebooks book book-smoke book-offline sync clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

install: $(STAMP)

## make test: lint, unit tests, notebook pairs in sync, every notebook and the book at smoke scale
## (then the offline check of that book).
test: $(STAMP)
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory unit
	$(MAKE) --no-print-directory pairs
	$(MAKE) --no-print-directory notebooks
	$(MAKE) --no-print-directory book-smoke
	$(MAKE) --no-print-directory book-offline

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

unit: $(STAMP)
	RIA_SCALE=smoke MPLBACKEND=Agg $(BIN)/pytest tests -q

pairs: $(STAMP)
	$(BIN)/python -m ria_core.notebook_pairs notebooks

notebooks: $(STAMP)
	RIA_SCALE=smoke RIA_SOLUTIONS=1 $(BIN)/pytest --nbmake --nbmake-timeout=$(NBMAKE_TIMEOUT) -q notebooks

book-smoke: $(STAMP)
	rm -rf book/_build/smoke
	RIA_SCALE=smoke RIA_SOLUTIONS=1 $(BIN)/jupyter-book build book $(BOOK_FLAGS) --path-output book/_build/smoke

## make book-offline: the smoke build loads no script, style sheet or font from outside the book.
book-offline: $(STAMP)
	RIA_BOOK_HTML=book/_build/smoke/_build/html $(BIN)/pytest -q tests/test_book_offline.py

## make book: execute every notebook at book scale and build the HTML into book/_build/html.
book: $(STAMP)
	rm -rf book/_build/html book/_build/jupyter_execute book/_build/.doctrees
	RIA_SCALE=book $(BIN)/python -m ria_core.book_runs --jobs $(BOOK_JOBS)
	RIA_SCALE=book RIA_SOLUTIONS=1 $(BIN)/jupyter-book build book $(BOOK_FLAGS)

## make sync: after editing a notebook's .py (or .ipynb), update its twin and strip outputs.
## The side changed since the last commit wins; FROM=py or FROM=ipynb decides when both changed.
sync: $(STAMP)
	$(BIN)/python -m ria_core.notebook_pairs notebooks --sync $(if $(FROM),--from $(FROM))

clean:
	rm -rf book/_build .ria_cache .pytest_cache
