"""The student edition of the notebooks: every exercise left to the student, no solution inside.

Run as ``python -m ria_core.teaching.student_edition notebooks --out student`` (``make student``,
or the console script ``ria-student-edition``). For each ``.ipynb`` of the folder it writes a
student notebook of the same name:

- the cells tagged ``solution`` (the solution code, the model answers of interpretation
  questions) and ``grader`` (the exact checks, with the expected values) are removed;
- outputs and execution counts are cleared, and the book's display tags (``hide-input``,
  ``remove-cell``, ...) dropped, since a student runs the notebook in Jupyter, not in the book;
- a first markdown cell says that this is the student edition and how answers are checked.

It refuses, naming the file and the cell, a notebook that would leak or could not be graded: an
exercise (a ``**Exercise N.**`` cell or a ``check_form("answer_N", ...)`` call) with no grader
cell, a grader cell with no ``check_form`` cell to follow, or a visible cell that contains
``expected_`` or calls the exact ``check(``. The cell convention is described in
:mod:`ria_core.teaching.exercises`.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import re
import sys
from pathlib import Path

import nbformat

SOLUTION_TAG = "solution"
GRADER_TAG = "grader"
REMOVED_TAGS = (SOLUTION_TAG, GRADER_TAG)
"""Cells with either tag are removed from the student edition."""

DISPLAY_TAGS = (
    "hide-input",
    "hide-output",
    "hide-cell",
    "remove-input",
    "remove-output",
    "remove-cell",
)
"""The book's display tags (of myst-nb), dropped from the student edition (Jupyter ignores them)."""

EXERCISE_HEADING = re.compile(r"\*\*Exercise\s+(\d+)\.\*\*")
QUESTION_HEADING = re.compile(r"\*\*Question\s+(\d+)\s*\(interpretation\)\.\*\*")
CHECK_FORM_CALL = re.compile(r"\bcheck_form\(\s*[\"'](\w+)[\"']")
CHECK_CALL = re.compile(r"(?<![\w])check\s*\(")
"""The exact check (``check(`` or ``ria_core.check(``), not ``check_form(``."""
GRADER_CHECK = re.compile(r"(?<![\w])check\s*\(\s*[\"'](\w+)[\"']")
EXPECTED_NAME = re.compile(r"\bexpected_\w*")

NOTICE = """\
> **Student edition of {name}.** The solutions and the grader's checks are not in this
> notebook. For each exercise, replace `answer_N = None` by your code, then run the
> `check_form` cell under it: it checks the *form* of your answer (its kind, shape and range),
> never its value, and prints "has the right form (it is graded later)". Answer each
> interpretation question in the markdown cell under it. Hand in this notebook filled in and
> saved; your instructor grades it with `ria-grade`, which puts the exact checks back and runs it.
"""


class LeakError(ValueError):
    """A notebook that cannot go to students: it would leak a solution or could not be graded."""


@dataclasses.dataclass(frozen=True)
class Exercises:
    """Where a notebook's exercises are: cell indices by answer name (``"answer_1"``)."""

    headings: dict[str, int]
    """The ``**Exercise N.**`` markdown cell of each exercise, by its answer name."""
    form_checks: dict[str, int]
    """The visible cell calling ``check_form("answer_N", ...)``."""
    graders: dict[str, list[int]]
    """The cells tagged ``grader`` that check each answer."""
    questions: dict[str, int]
    """The ``**Question N (interpretation).**`` markdown cell, by ``"question_N"``."""

    @property
    def names(self) -> list[str]:
        """Every answer name of the notebook, in order of exercise number."""
        every = set(self.headings) | set(self.form_checks) | set(self.graders)
        return sorted(every, key=_number)


def tags(cell: nbformat.NotebookNode) -> list[str]:
    """The tags of a cell (an empty list when it has none)."""
    return list(cell.get("metadata", {}).get("tags", []))


def is_hidden_from_students(cell: nbformat.NotebookNode) -> bool:
    """Whether the student edition removes the cell (tagged ``solution`` or ``grader``)."""
    return any(tag in REMOVED_TAGS for tag in tags(cell))


def find_exercises(nb: nbformat.NotebookNode) -> Exercises:
    """Locate the exercise, check_form, grader and question cells of an instructor notebook."""
    headings, form_checks, graders, questions = {}, {}, {}, {}
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            if is_hidden_from_students(cell):
                continue
            for number in EXERCISE_HEADING.findall(cell.source):
                headings.setdefault(f"answer_{number}", index)
            for number in QUESTION_HEADING.findall(cell.source):
                questions.setdefault(f"question_{number}", index)
        elif cell.cell_type == "code":
            if GRADER_TAG in tags(cell):
                for name in GRADER_CHECK.findall(cell.source):
                    graders.setdefault(name, []).append(index)
            elif not is_hidden_from_students(cell):
                for name in CHECK_FORM_CALL.findall(cell.source):
                    form_checks.setdefault(name, index)
    return Exercises(headings, form_checks, graders, questions)


def leaks(nb: nbformat.NotebookNode, label: str = "notebook") -> list[str]:
    """Everything that stops ``nb`` from going to students, one message each (empty: none).

    ``label`` (the file's name) starts every message, with the cell's index and first line.
    """
    problems = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code" or is_hidden_from_students(cell):
            continue
        where = f"{label}, cell {index} ({_first_line(cell.source)!r})"
        if EXPECTED_NAME.search(cell.source):
            problems.append(
                f"{where}: a visible cell holds {EXPECTED_NAME.search(cell.source).group()!r} "
                "(an expected value belongs in a cell tagged 'grader')"
            )
        if CHECK_CALL.search(cell.source):
            problems.append(
                f"{where}: a visible cell calls the exact check(...) (it belongs in a cell "
                "tagged 'grader'; the visible cell calls check_form)"
            )
    found = find_exercises(nb)
    for name in found.names:
        number = _number(name)
        at = found.form_checks.get(name, found.headings.get(name))
        if name not in found.graders:
            problems.append(
                f"{label}, cell {at}: exercise {number} ({name}) has no grader cell (a cell "
                f"tagged 'grader' calling check({name!r}, ...))"
            )
        elif name not in found.form_checks:
            problems.append(
                f"{label}, cell {found.graders[name][0]}: the grader cell of exercise {number} "
                f"has no visible check_form({name!r}, ...) cell to follow in the student edition"
            )
    return problems


def student_notebook(nb: nbformat.NotebookNode, label: str = "notebook") -> nbformat.NotebookNode:
    """The student edition of one instructor notebook (``nb`` itself is not changed).

    Raises:
        LeakError: ``nb`` would leak a solution or could not be graded (see :func:`leaks`).
    """
    problems = leaks(nb, label)
    if problems:
        raise LeakError("\n".join(problems))
    out = copy.deepcopy(nb)
    out.cells = [cell for cell in out.cells if not is_hidden_from_students(cell)]
    for cell in out.cells:
        kept = [tag for tag in tags(cell) if tag not in DISPLAY_TAGS]
        if kept:
            cell.metadata["tags"] = kept
        else:
            cell.metadata.pop("tags", None)
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    out.metadata.pop("jupytext", None)  # a student's copy is no jupytext pair
    notice = nbformat.v4.new_markdown_cell(NOTICE.format(name=label))
    notice.metadata["tags"] = ["student-edition"]
    out.cells.insert(0, notice)
    return out


def write_student_edition(source: Path, out: Path) -> list[Path]:
    """Write the student edition of every ``.ipynb`` of ``source`` into ``out``.

    Every notebook is checked before any is written, so a refusal leaves ``out`` as it was.

    Returns:
        The notebooks written.

    Raises:
        LeakError: One or more notebooks would leak or could not be graded; the message lists
            every problem of every notebook.
    """
    paths = sorted(Path(source).glob("*.ipynb"))
    if not paths:
        raise FileNotFoundError(f"no .ipynb notebooks in {source}")
    editions, problems = [], []
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        try:
            editions.append((path.name, student_notebook(nb, path.name)))
        except LeakError as err:
            problems.append(str(err))
    if problems:
        raise LeakError("\n".join(problems))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, nb in editions:
        nbformat.write(nb, out / name)
        written.append(out / name)
    return written


def _number(name: str) -> int:
    digits = re.findall(r"\d+", name)
    return int(digits[-1]) if digits else 0


def _first_line(source: str) -> str:
    line = next((s for s in source.splitlines() if s.strip()), "")
    return line[:60]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="ria-student-edition",
        description="Write the student edition of a folder of instructor notebooks: no solution "
        "cells, no grader cells, no outputs.",
    )
    parser.add_argument("notebooks", type=Path, help="folder of instructor .ipynb notebooks")
    parser.add_argument("--out", type=Path, default=Path("student"), help="output folder")
    args = parser.parse_args(argv)
    try:
        written = write_student_edition(args.notebooks, args.out)
    except (LeakError, FileNotFoundError) as err:
        print(f"ria-student-edition: refused, nothing written:\n{err}", file=sys.stderr)
        return 1
    print(f"wrote the student edition of {len(written)} notebooks into {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
