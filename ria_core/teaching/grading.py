"""Grade a folder of filled-in student notebooks: the exact checks put back, each notebook run.

Run as ``python -m ria_core.teaching.grading SUBMISSIONS --source notebooks --out grades.csv`` (or
the console script ``ria-grade``). Each student notebook (``*.ipynb`` anywhere under SUBMISSIONS,
e.g. one folder per student) is matched by file name to the instructor notebook of ``--source``
(failing that, to the one whose name it contains). Every instructor cell tagged ``grader`` goes back
right after the student's cell that calls ``check_form("answer_N", ...)``, and the notebook runs in
a fresh kernel (nbclient, ``RIA_SCALE`` from the environment, ``RIA_SOLUTIONS`` unset, a timeout per
cell, a cell that raises does not stop the rest). The kernel runs in grading mode (``RIA_GRADING``,
see :mod:`ria_core.teaching.exercises`): each check records its verdict instead of raising.

Each exercise gets a verdict: ``passed``, ``wrong`` (the exact check, or the form, failed),
``empty`` (still a placeholder) or ``error`` (the answer could not be checked: a cell raised, or
the submission lost its check_form cell). Interpretation questions are listed as ``to grade by
hand`` with the student's text (``empty`` when unanswered). The CSV has one row per exercise
and question (student file, chapter, exercise, verdict, message); a summary per notebook is
printed. A submission that calls the exact ``check(`` or names an ``expected_`` value itself is
flagged in its messages: a student's code runs in the grading kernel, so grades rest on trust
there, and the flag points the instructor at the cells to read.

Why this module and not the ecosystem's tools (measured Dec 2026 in throwaway venvs, Python
3.11, as root, no Jupyter server): nbgrader 0.9.6 takes 43 s, 99 packages and 315 MB
(JupyterLab, notebook, SQLAlchemy, alembic, which it calls from PATH), runs without a server but
needs a course folder and a gradebook database, reads ``.ipynb`` only (it copied a jupytext
``.py`` into the release unchanged, solutions and all) and ignores our tags (its own cell
metadata marks solutions). otter-grader 7.0.0 takes 40 s, 86 packages and 531 MB, its ``otter
grade`` runs in Docker containers (no Docker daemon here; ``otter run`` grades one file) and its
``otter assign`` needs its own raw-cell markup. sphinx-exercise 1.2.1 (one package in our venv)
fits code cells only through extra ``solution-start``/``solution-end`` cells: myst-nb's
``hide-input`` tag already collapses a solution. This module adds no dependency (nbclient and
nbformat come with Jupyter Book) and reads the tags the book renders with.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import numbers
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

import nbformat

from ria_core.teaching.exercises import (
    EMPTY,
    GRADING_VARIABLE,
    PASSED,
    SOLUTIONS_VARIABLE,
    WRONG,
)
from ria_core.teaching.student_edition import (
    CHECK_CALL,
    CHECK_FORM_CALL,
    EXPECTED_NAME,
    QUESTION_HEADING,
    REMOVED_TAGS,
    find_exercises,
    tags,
)

ERROR = "error"
"""The verdict of an exercise that could not be checked (a cell raised, or no check ran)."""
BY_HAND = "to grade by hand"
"""The verdict of an answered interpretation question."""
VERDICTS = (PASSED, WRONG, EMPTY, ERROR)
"""The verdicts of a code exercise, in the order of the summary."""
COLUMNS = ("student_file", "chapter", "exercise", "verdict", "message")
"""The columns of the grades CSV, one row per exercise or question of a submission."""
UNANSWERED = "*your answer here.*"
"""The placeholder text of an interpretation question's answer cell (compared in lower case)."""

DEFAULT_TIMEOUT = 900
"""Seconds one cell may run before the notebook is stopped (the book's nbmake timeout)."""


@dataclasses.dataclass(frozen=True)
class Grade:
    """One row of the grades: the verdict on one exercise or question of one submission."""

    student_file: str
    chapter: str
    exercise: str
    verdict: str
    message: str


def graded_notebook(
    student: nbformat.NotebookNode, instructor: nbformat.NotebookNode
) -> tuple[nbformat.NotebookNode, dict[str, int], list[str]]:
    """The student notebook with each instructor grader cell inserted after its check_form cell.

    Returns:
        The notebook to run; the index of each inserted grader cell by answer name (the first,
        when an answer has several); and the answer names that found no place (the submission
        has no cell calling ``check_form`` or assigning the answer).
    """
    found = find_exercises(instructor)
    graders = {name: [instructor.cells[i] for i in at] for name, at in found.graders.items()}
    # Cells a student added with the instructor's tags have no say in the grade.
    cells = [c for c in student.cells if not any(t in REMOVED_TAGS for t in tags(c))]
    after: dict[str, int] = {}
    for index, cell in enumerate(cells):
        if cell.cell_type != "code":
            continue
        for name in CHECK_FORM_CALL.findall(cell.source):
            after.setdefault(name, index)
    for name in graders:  # no check_form cell left: after the last cell assigning the answer
        if name not in after:
            assigning = re.compile(rf"^\s*{re.escape(name)}\s*=", re.MULTILINE)
            hits = [i for i, c in enumerate(cells) if c.cell_type == "code"]
            hits = [i for i in hits if assigning.search(cells[i].source)]
            if hits:
                after[name] = hits[-1]
    out = nbformat.v4.new_notebook(metadata=student.metadata)
    inserted: dict[str, int] = {}
    for index, cell in enumerate(cells):
        out.cells.append(cell)
        for name in sorted((n for n, i in after.items() if i == index and n in graders)):
            for grader in graders[name]:
                inserted.setdefault(name, len(out.cells))
                copy = nbformat.from_dict(dict(grader))
                copy.outputs, copy.execution_count = [], None
                out.cells.append(copy)
    missing = [name for name in graders if name not in inserted]
    return out, inserted, missing


def run_notebook(
    nb: nbformat.NotebookNode, *, cwd: Path, record: Path, timeout: int, kernel: str
) -> None:
    """Execute ``nb`` in place in a fresh kernel in grading mode (verdicts go to ``record``)."""
    from nbclient import NotebookClient

    env = dict(os.environ)
    env.pop(SOLUTIONS_VARIABLE, None)  # the student's answers, not the solutions
    env[GRADING_VARIABLE] = str(record)
    env.setdefault("MPLBACKEND", "Agg")
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name=kernel,
        allow_errors=True,  # a cell that raises must not stop the grading of the others
        resources={"metadata": {"path": str(cwd)}},
    )
    client.execute(env=env)


def _recorded(record: Path) -> list[dict]:
    if not record.exists():
        return []
    lines = record.read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def _cell_error(cell: nbformat.NotebookNode) -> str | None:
    for output in cell.get("outputs", []):
        if output.get("output_type") == "error":
            return f"{output.get('ename')}: {output.get('evalue')}"
    return None


def _first_error(nb: nbformat.NotebookNode, before: int) -> str | None:
    """The first error of the cells before index ``before``, with the cell index."""
    for index, cell in enumerate(nb.cells[:before]):
        error = _cell_error(cell)
        if error:
            return f"cell {index} raised {error}"
    return None


def verdicts(
    nb: nbformat.NotebookNode, inserted: dict[str, int], missing: list[str], records: list[dict]
) -> dict[str, tuple[str, str]]:
    """The verdict and message of each exercise of an executed graded notebook.

    The exact check's last record decides; without one, a wrong or empty form does; without
    that, the exercise is an ``error`` with the error of its grader cell, or of the first cell
    that raised before it.
    """
    by_name: dict[str, dict[str, dict]] = {}
    for line in records:
        by_name.setdefault(line["name"], {})[line["stage"]] = line
    out = {}
    for name in sorted([*inserted, *missing], key=_number):
        got = by_name.get(name, {})
        if "check" in got:
            out[name] = (got["check"]["verdict"], got["check"]["message"])
        elif got.get("form", {}).get("verdict") in (WRONG, EMPTY):
            out[name] = (got["form"]["verdict"], got["form"]["message"])
        elif name in missing:
            out[name] = (
                ERROR,
                f"the submission has no cell calling check_form({name!r}, ...) or assigning "
                f"{name}: it cannot be checked",
            )
        else:
            at = inserted[name]
            error = _cell_error(nb.cells[at]) if at < len(nb.cells) else None
            earlier = _first_error(nb, at)
            why = f"the check raised {error}" if error else "the check did not run"
            out[name] = (ERROR, why + (f" (first error: {earlier})" if earlier else ""))
    return out


def questions(student: nbformat.NotebookNode) -> dict[str, tuple[str, str]]:
    """Each interpretation question of a submission: ``to grade by hand`` with the student's
    text (the markdown cell right below the question, as the convention asks), or ``empty``
    (that cell still reads "*Your answer here.*", or there is none)."""
    out = {}
    cells = student.cells
    for index, cell in enumerate(cells):
        if cell.cell_type != "markdown":
            continue
        for number in QUESTION_HEADING.findall(cell.source):
            below = cells[index + 1] if index + 1 < len(cells) else None
            answer = ""
            if below is not None and below.cell_type == "markdown":
                if not QUESTION_HEADING.search(below.source):
                    answer = below.source.strip()
            if not answer or answer.lower() == UNANSWERED:
                out[f"question_{number}"] = (EMPTY, "no answer written")
            else:
                out[f"question_{number}"] = (BY_HAND, answer)
    return out


def suspicious_cells(student: nbformat.NotebookNode) -> list[str]:
    """Cells of a submission that call the exact check or name an expected value themselves."""
    flags = []
    for index, cell in enumerate(student.cells):
        if cell.cell_type == "code" and (
            CHECK_CALL.search(cell.source) or EXPECTED_NAME.search(cell.source)
        ):
            flags.append(f"cell {index}")
    return flags


def instructor_for(student_path: Path, source: Path) -> Path | None:
    """The instructor notebook of a submission: the one of the same file name, else the one
    whose name the submission's contains (``alice_01_dynamics_families.ipynb``), if only one
    does; None when none matches."""
    exact = Path(source) / student_path.name
    if exact.exists():
        return exact
    stem = student_path.stem.lower()
    within = [p for p in sorted(Path(source).glob("*.ipynb")) if p.stem.lower() in stem]
    return within[0] if len(within) == 1 else None


def grade_notebook(
    student_path: Path,
    source: Path,
    *,
    label: str | None = None,
    timeout: int = DEFAULT_TIMEOUT,
    kernel: str = "python3",
) -> list[Grade]:
    """Grade one student notebook against the instructor notebook of the same name in
    ``source``; one :class:`Grade` per exercise and interpretation question."""
    label = label or student_path.name
    instructor_path = instructor_for(student_path, source)
    if instructor_path is None:
        return [
            Grade(
                label,
                student_path.stem,
                "-",
                ERROR,
                f"no instructor notebook matches {student_path.name} in {Path(source).name}/",
            )
        ]
    chapter = instructor_path.stem
    instructor = nbformat.read(instructor_path, as_version=4)
    try:
        student = nbformat.read(student_path, as_version=4)
    except Exception as err:  # a truncated or hand-edited file: say so, grade the others
        return [Grade(label, chapter, "-", ERROR, f"cannot read the notebook ({err})")]
    nb, inserted, missing = graded_notebook(student, instructor)
    with tempfile.TemporaryDirectory(prefix="ria-grade-") as tmp:
        record = Path(tmp) / "verdicts.jsonl"
        try:
            run_notebook(
                nb,
                cwd=instructor_path.parent.resolve(),
                record=record,
                timeout=timeout,
                kernel=kernel,
            )
            failure = None
        except Exception as err:  # a timeout or a dead kernel: keep the verdicts recorded
            failure = f"{type(err).__name__}: {str(err).strip().splitlines()[-1][:200]}"
        records = _recorded(record)
    found = verdicts(nb, inserted, missing, records)
    flags = suspicious_cells(student)
    note = (
        f" [flag: the submission calls check( or names expected_ itself in {', '.join(flags)}]"
        if flags
        else ""
    )
    grades = []
    for name, (verdict, message) in found.items():
        if verdict == ERROR and failure:
            message = f"{message}; the run stopped: {failure}"
        grades.append(Grade(label, chapter, name, verdict, message + note))
    for name, (verdict, message) in questions(student).items():
        grades.append(Grade(label, chapter, name, verdict, message))
    return grades


def grade_folder(
    submissions: Path,
    source: Path,
    *,
    timeout: int = DEFAULT_TIMEOUT,
    kernel: str = "python3",
    jobs: int = 1,
    echo: bool = True,
) -> list[Grade]:
    """Grade every ``*.ipynb`` under ``submissions``, ``jobs`` kernels at a time; print a summary
    line per notebook. The grades come in the order of the files' paths, whatever ``jobs``."""
    from concurrent.futures import ThreadPoolExecutor

    submissions = Path(submissions)
    paths = sorted(p for p in submissions.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
    if not paths:
        raise FileNotFoundError(f"no .ipynb notebooks under {submissions}")
    labels = [path.relative_to(submissions).as_posix() for path in paths]

    def one(index: int) -> list[Grade]:
        # Each kernel is its own process; the threads only wait on them.
        return grade_notebook(
            paths[index], source, label=labels[index], timeout=timeout, kernel=kernel
        )

    grades = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for label, mine in zip(labels, pool.map(one, range(len(paths))), strict=True):
            grades.extend(mine)
            if echo:
                print(summary(label, mine), flush=True)
    return grades


def summary(label: str, grades: list[Grade]) -> str:
    """One line: how many exercises of a notebook got each verdict, and the questions left."""
    counts = {
        v: sum(g.verdict == v for g in grades if g.exercise.startswith("answer")) for v in VERDICTS
    }
    by_hand = sum(g.verdict == BY_HAND for g in grades)
    unanswered = sum(g.verdict == EMPTY for g in grades if g.exercise.startswith("question"))
    text = ", ".join(f"{n} {v}" for v, n in counts.items())
    return f"{label}: {text}; {by_hand} question(s) to grade by hand, {unanswered} unanswered"


def write_csv(grades: list[Grade], path: Path) -> None:
    """Write the grades as CSV, one row per exercise or question, columns :data:`COLUMNS`."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for g in grades:
            writer.writerow([getattr(g, column) for column in COLUMNS])


def wrong_like(value: Any, *, low: float | None = None, high: float | None = None) -> Any:
    """A wrong answer of the same form as ``value``: to test that a grader cell can fail.

    A lecturer checks a new exercise by grading its solution (it must pass) and this (it must
    be ``wrong``). The result keeps the kind, the shape and the range ``[low, high]`` of
    ``value``: ``not value`` for a bool; ``value + 1`` (or ``- 1`` at ``high``) for a whole
    number; for a number or an array, a value far from it inside the range (each entry moved
    to the far end of a bounded range, or by ``1 + |value|``); a string gets a suffix.

    Raises:
        TypeError: No wrong answer of that kind is known (a dict, a Config, ...).
    """
    import numpy as np

    from ria_core.teaching.exercises import _is_array, _is_bool, _is_tensor

    if _is_bool(value):
        return not bool(value)
    if isinstance(value, str):
        return value + "_wrong"
    if isinstance(value, numbers.Integral):
        return value - 1 if high is not None and value + 1 > high else value + 1
    if isinstance(value, numbers.Real):
        x = float(value)
        bounded = low is not None and high is not None
        for candidate in (
            *((low if x - low > high - x else high,) if bounded else ()),
            x + 1 + abs(x),
            x - 1 - abs(x),
        ):
            inside = (low is None or candidate >= low) and (high is None or candidate <= high)
            if inside and candidate != x:
                return type(value)(candidate) if isinstance(value, float) else candidate
        raise TypeError(f"no wrong number inside [{low}, {high}] differs from {x}")
    if _is_array(value) or isinstance(value, list | tuple):
        array = value.detach().cpu().numpy() if _is_tensor(value) else np.asarray(value)
        x = array.astype(float)
        if low is not None and high is not None:
            moved = np.where(x - low > high - x, low, high)
        elif high is not None:
            moved = x - 1 - np.abs(x)
        else:
            moved = x + 1 + np.abs(x)
        if _is_tensor(value):
            import torch

            return torch.as_tensor(moved, dtype=value.dtype)
        if isinstance(value, np.ndarray):
            return moved.astype(value.dtype) if value.dtype.kind == "f" else moved
        return type(value)(moved.tolist())
    raise TypeError(f"wrong_like() knows no wrong answer for a {type(value).__name__}")


def _number(name: str) -> int:
    digits = re.findall(r"\d+", name)
    return int(digits[-1]) if digits else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="ria-grade",
        description="Grade a folder of filled-in student notebooks against the instructor "
        "notebooks: the exact checks put back, each notebook executed.",
    )
    parser.add_argument(
        "submissions",
        type=Path,
        help="folder of student .ipynb (searched recursively, e.g. one subfolder per student)",
    )
    parser.add_argument(
        "--source",
        type=Path,
        default=Path("notebooks"),
        help="folder of the instructor notebooks (default: notebooks)",
    )
    parser.add_argument("--out", type=Path, default=Path("grades.csv"), help="CSV to write")
    parser.add_argument(
        "--timeout",
        type=int,
        default=DEFAULT_TIMEOUT,
        help="seconds one cell may run (default %(default)s)",
    )
    parser.add_argument("--kernel", default="python3", help="Jupyter kernel to run them in")
    parser.add_argument(
        "--jobs", type=int, default=1, help="notebooks run at a time (default %(default)s)"
    )
    args = parser.parse_args(argv)
    if not args.source.is_dir():
        parser.error(f"--source {args.source} is not a folder")
    try:
        grades = grade_folder(
            args.submissions,
            args.source,
            timeout=args.timeout,
            kernel=args.kernel,
            jobs=args.jobs,
        )
    except FileNotFoundError as err:
        print(f"ria-grade: {err}", file=sys.stderr)
        return 1
    write_csv(grades, args.out)
    print(f"wrote {len(grades)} rows to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
