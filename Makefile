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
# -W: every warning fails the build, and so does a notebook cell that raises (myst-nb reports
# it as a warning, with its traceback: nb_execution_show_tb in book/_config.yml). That makes the
# smoke book build the notebook test of `make test`.
BOOK_FLAGS := -W -n --keep-going
# make unit runs the unit tests on this many pytest-xdist workers (auto: one per core). Tests go
# to whichever worker is free (--dist loadgroup), except that a module marked
# xdist_group (test_runs, test_trust: their module fixtures train runs) stays on one worker.
TEST_JOBS ?= auto
# Before Jupyter Book runs, the book's shared models are trained, then its notebooks executed,
# this many at a time (ria_core.teaching.book_runs), into the build's jupyter-cache, which Jupyter Book
# reads (execute_notebooks: cache) and make empties before every build.
BOOK_JOBS ?= 2
NOTEBOOK_CACHE := book/_build/.jupyter_cache
SMOKE_CACHE := book/_build/smoke/_build/.jupyter_cache
# The exercises' solution cells run only with RIA_SOLUTIONS=1 (ria_core.teaching.exercises): the
# notebooks, book-smoke and book targets set it, so CI and the built book check and show them;
# a reader's Run All leaves the exercises to the reader.

.PHONY: install test lint unit pairs notebooks book book-smoke book-offline sync student clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

install: $(STAMP)

## make test: lint, unit tests (in parallel), notebook pairs in sync, then the book at smoke
## scale, which executes every notebook once (a cell that raises fails it), and the offline check
## of that book. The book runs each exercise's solution and its grader cell (RIA_SOLUTIONS=1), so
## a solution the grader rejects fails it; the unit tests make the student edition of every
## notebook and grade chapter 1's, filled right, wrong and empty (tests/test_grading.py).
test: $(STAMP)
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory unit
	$(MAKE) --no-print-directory pairs
	$(MAKE) --no-print-directory book-smoke
	$(MAKE) --no-print-directory book-offline

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

unit: $(STAMP)
	RIA_SCALE=smoke MPLBACKEND=Agg $(BIN)/pytest tests -q -n $(TEST_JOBS) --dist loadgroup

pairs: $(STAMP)
	$(BIN)/python -m ria_core.teaching.notebook_pairs notebooks

## make notebooks: every notebook under nbmake at smoke scale, without building the book. Not part
## of `make test`, whose smoke book build executes each notebook once already.
notebooks: $(STAMP)
	RIA_SCALE=smoke RIA_SOLUTIONS=1 $(BIN)/pytest --nbmake --nbmake-timeout=$(NBMAKE_TIMEOUT) -q notebooks

## make book-smoke: the book at smoke scale, its shared models trained first, BOOK_JOBS at a time.
book-smoke: $(STAMP)
	rm -rf book/_build/smoke
	RIA_SCALE=smoke RIA_SOLUTIONS=1 $(BIN)/python -m ria_core.teaching.book_runs --jobs $(BOOK_JOBS) \
		--notebooks book/notebooks --cache $(SMOKE_CACHE)
	RIA_SCALE=smoke RIA_SOLUTIONS=1 $(BIN)/jupyter-book build book $(BOOK_FLAGS) --path-output book/_build/smoke

## make book-offline: the smoke build loads no script, style sheet or font from outside the book.
book-offline: $(STAMP)
	RIA_BOOK_HTML=book/_build/smoke/_build/html $(BIN)/pytest -q tests/test_book_offline.py

## make book: execute every notebook at book scale and build the HTML into book/_build/html.
book: $(STAMP)
	rm -rf book/_build/html book/_build/jupyter_execute book/_build/.doctrees $(NOTEBOOK_CACHE)
	RIA_SCALE=book RIA_SOLUTIONS=1 $(BIN)/python -m ria_core.teaching.book_runs --jobs $(BOOK_JOBS) \
		--notebooks book/notebooks --cache $(NOTEBOOK_CACHE)
	RIA_SCALE=book RIA_SOLUTIONS=1 $(BIN)/jupyter-book build book $(BOOK_FLAGS)

## make sync: after editing a notebook's .py (or .ipynb), update its twin and strip outputs.
## The side changed since the last commit wins; FROM=py or FROM=ipynb decides when both changed.
## Then the introduction's table of the main path is rewritten from the chapters' cards.
sync: $(STAMP)
	$(BIN)/python -m ria_core.teaching.notebook_pairs notebooks --sync $(if $(FROM),--from $(FROM))
	$(BIN)/python -m ria_core.teaching.book_path book/intro.md

## make student: the student edition of the notebooks in student/ (no solution or grader cells,
## no outputs; ria_core.teaching.student_edition). It refuses a notebook whose visible cells leak
## an expected value or whose exercise has no grader cell. Grade filled-in copies with
## `$(BIN)/ria-grade SUBMISSIONS --source notebooks --out grades.csv`.
student: $(STAMP)
	rm -rf student
	$(BIN)/python -m ria_core.teaching.student_edition notebooks --out student

clean:
	rm -rf book/_build .ria_cache .pytest_cache
