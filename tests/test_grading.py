"""Grading end to end, through the real commands, on a small instructor notebook built here:
the student edition holds no solution, and right, wrong, empty and broken answers get their
verdicts (``passed``, ``wrong``, ``empty``, ``error``) in the CSV."""

from __future__ import annotations

import ast
import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from ria_core.teaching.grading import Grade, graded_notebook, questions, summary, wrong_like
from ria_core.teaching.student_edition import find_exercises, student_notebook, tags
from ria_core.teaching.student_edition import main as student_edition_main

# One worker runs this module (make unit's --dist loadgroup): its module fixtures run notebooks
# in kernels, and a second worker would run them again.
pytestmark = pytest.mark.xdist_group("test_grading")

IMPORTS = (
    "import numpy as np\n"
    "from ria_core.teaching.exercises import check, check_form, solutions_enabled\n"
    "x = np.arange(4.0)"
)
# (task, solution, check_form call, grader) of each exercise of the fixture chapter
EXERCISES = [
    (
        "Store the mean of `x` in `answer_1` (a float).",
        "answer_1 = float(x.mean())",
        'check_form("answer_1", answer_1, kind=float)',
        'expected_1 = 1.5\ncheck("answer_1", answer_1, expected_1, tol=1e-9, hint="sum / n")',
    ),
    (
        "Store `x` squared in `answer_2` (an array of shape (4,)).",
        "answer_2 = x**2",
        'check_form("answer_2", answer_2, kind="array", shape=(4,))',
        'expected_2 = np.array([0.0, 1.0, 4.0, 9.0])\ncheck("answer_2", answer_2, expected_2)',
    ),
    (
        "Is the largest entry of `x` above 2? Store True or False in `answer_3`.",
        "answer_3 = bool(x.max() > 2)",
        'check_form("answer_3", answer_3, kind=bool)',
        'expected_3 = True\ncheck("answer_3", answer_3, expected_3)',
    ),
]
QUESTION = "**Question 1 (interpretation).** Why is the mean of `x` not one of its entries?"
MODEL_ANSWER = ":::{admonition} Model answer (for instructors)\n:class: dropdown\nSECRET\n:::"
RIGHT = {1: "answer_1 = float(np.mean(x))", 2: "answer_2 = x * x", 3: "answer_3 = True"}


def _code(source, *tags):
    cell = nbformat.v4.new_code_cell(source)
    if tags:
        cell.metadata["tags"] = list(tags)
    return cell


def _markdown(source, *tags):
    cell = nbformat.v4.new_markdown_cell(source)
    if tags:
        cell.metadata["tags"] = list(tags)
    return cell


def instructor_notebook() -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.cells = [_markdown("# A fixture chapter"), _code(IMPORTS, "hide-input")]
    for number, (task, solution, form, grader) in enumerate(EXERCISES, start=1):
        nb.cells += [
            _markdown(f"**Exercise {number}.** {task}"),
            _code(f"answer_{number} = None  # your code here"),
            _code(f"if solutions_enabled():\n    {solution}", "solution", "hide-input"),
            _code(form),
            _code(grader, "grader", "remove-cell"),
        ]
    nb.cells += [
        _markdown(QUESTION),
        _markdown("*Your answer here.*"),
        _markdown(MODEL_ANSWER, "solution"),
        _code('print("the end")'),
    ]
    return nb


def _run(module, *args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", f"ria_core.teaching.{module}", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


@pytest.fixture(scope="module")
def chapter(tmp_path_factory):
    """The instructor folder and its student edition, made by the real command."""
    root = tmp_path_factory.mktemp("course")
    source = root / "notebooks"
    source.mkdir()
    nbformat.write(instructor_notebook(), source / "01_fixture.ipynb")
    done = _run("student_edition", source, "--out", root / "student")
    assert done.returncode == 0, done.stderr
    assert "wrote the student edition of 1 notebooks" in done.stdout
    return source, nbformat.read(root / "student" / "01_fixture.ipynb", as_version=4)


def fill(student, answers, question=None):
    """A copy of the student notebook with answer cells replaced (by exercise number)."""
    nb = nbformat.from_dict(student)
    for cell in nb.cells:
        for number, code in answers.items():
            if cell.source.startswith(f"answer_{number} = None"):
                cell.source = code
        if question is not None and cell.source == "*Your answer here.*":
            cell.source = question
    return nb


# ---------------------------------------------------------------------- the student edition
def test_the_student_edition_holds_no_solution(chapter):
    _, student = chapter
    every = "\n".join(cell.source for cell in student.cells)
    assert "expected_" not in every and "check(" not in every.replace("check_form(", "")
    assert "SECRET" not in every
    for _, solution, _, grader in EXERCISES:
        assert solution not in every and grader not in every
    assert all("solutions_enabled():" not in cell.source for cell in student.cells)
    tags = [t for cell in student.cells for t in cell.metadata.get("tags", [])]
    assert tags == ["student-edition"]  # the display tags are dropped too
    assert student.cells[0].source.startswith("> **Student edition of 01_fixture.ipynb.**")
    # the learner's cells, the checks of form and the question stay
    for number, (_, _, form, _) in enumerate(EXERCISES, start=1):
        assert f"answer_{number} = None  # your code here" in every and form in every
    assert QUESTION in every


def test_a_run_all_of_the_student_edition_checks_form_only(chapter, tmp_path):
    _, student = chapter
    from nbclient import NotebookClient

    nb = fill(student, RIGHT)
    NotebookClient(nb, timeout=120, kernel_name="python3").execute()
    printed = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    assert printed.count("has the right form (it is graded later)") == 3
    assert "correct" not in printed


def _write(nb, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _untag(cell):
    cell.metadata.pop("tags")


# The fixture's cells: 0 title, 1 imports; exercise N at 2 + 5 (N - 1): task, answer, solution,
# check_form, grader; 17 the question, 18 its answer, 19 the model answer.
@pytest.mark.parametrize(
    ("message", "make_leak"),
    [
        (
            r"cell 6 \('expected_1 = 1.5'\): a visible cell holds 'expected_1'",
            lambda nb: _untag(nb.cells[6]),
        ),
        (
            r"cell 6 \('expected_1 = 1.5'\): a visible cell calls the exact check",
            lambda nb: _untag(nb.cells[6]),
        ),
        (
            r"01_fixture.ipynb, cell 10: the grader cell of exercise 2 has no visible check_form",
            lambda nb: nb.cells.pop(10),
        ),
        (
            r"01_fixture.ipynb, cell 15: exercise 3 \(answer_3\) has no grader cell",
            lambda nb: nb.cells.pop(16),
        ),
        (
            r"cell 5 \('check_form\(\"answer_1\".*calls the exact check",
            lambda nb: setattr(nb.cells[5], "source", nb.cells[5].source + "\nria_core.check(1)"),
        ),
    ],
)
def test_the_student_edition_refuses_a_leak_naming_file_and_cell(
    tmp_path, capsys, message, make_leak
):
    nb = instructor_notebook()
    make_leak(nb)
    _write(nb, tmp_path / "src" / "01_fixture.ipynb")
    nbformat.write(instructor_notebook(), tmp_path / "src" / "00_fine.ipynb")
    # main() in process: the same path as the command, without a second import of torch
    assert student_edition_main([str(tmp_path / "src"), "--out", str(tmp_path / "out")]) == 1
    stderr = capsys.readouterr().err
    assert "refused, nothing written" in stderr
    assert re.search(message, stderr), stderr
    assert "00_fine" not in stderr
    assert not (tmp_path / "out").exists()  # not even the notebook without a leak


# ---------------------------------------------------------------------- grading
@pytest.fixture(scope="module")
def grades(chapter, tmp_path_factory):
    """Three students graded by the real command: all right, wrong and empty, broken."""
    source, student = chapter
    subs = tmp_path_factory.mktemp("submissions")
    _write(
        fill(student, RIGHT, question="Four values 0..3 average to 1.5."),
        subs / "alice" / "01_fixture.ipynb",
    )
    _write(
        fill(student, {1: "answer_1 = 2.0", 2: "answer_2 = x[:3] ** 2"}),
        subs / "bob" / "01_fixture.ipynb",
    )
    _write(
        fill(student, {1: "answer_1 = 1 / 0", 2: RIGHT[2], 3: "answer_3 = False"}),
        subs / "carol" / "01_fixture.ipynb",
    )
    _write(fill(student, {}), subs / "dave" / "02_unknown.ipynb")
    _write(fill(student, {1: RIGHT[1]}), subs / "erin_01_fixture.ipynb")  # renamed by a student
    out = subs / "grades.csv"
    done = _run(
        "grading", subs, "--source", source, "--out", out, "--timeout", "120", "--jobs", "2"
    )
    assert done.returncode == 0, done.stderr
    with out.open() as f:
        rows = list(csv.DictReader(f))
    return done.stdout, {(r["student_file"], r["exercise"]): r for r in rows}


def _verdicts(rows, student):
    return {ex: r["verdict"] for (who, ex), r in rows.items() if who.startswith(student)}


def test_right_answers_pass_and_the_question_waits_for_a_human(grades):
    _, rows = grades
    assert _verdicts(rows, "alice/") == {
        "answer_1": "passed",
        "answer_2": "passed",
        "answer_3": "passed",
        "question_1": "to grade by hand",
    }
    assert rows[("alice/01_fixture.ipynb", "question_1")]["message"].startswith("Four values")
    assert rows[("alice/01_fixture.ipynb", "answer_1")]["chapter"] == "01_fixture"


def test_wrong_and_empty_answers_are_told_apart(grades):
    _, rows = grades
    assert _verdicts(rows, "bob/") == {
        "answer_1": "wrong",
        "answer_2": "wrong",
        "answer_3": "empty",
        "question_1": "empty",
    }
    wrong = rows[("bob/01_fixture.ipynb", "answer_1")]["message"]
    assert wrong.startswith("answer_1 = 2 is too large") and wrong.endswith("Hint: sum / n")
    shape = rows[("bob/01_fixture.ipynb", "answer_2")]["message"]
    assert "has shape (3,), expected shape (4,)" in shape


def test_an_answer_that_raises_is_an_error_and_the_rest_is_still_graded(grades):
    _, rows = grades
    assert _verdicts(rows, "carol/") == {
        "answer_1": "error",
        "answer_2": "passed",
        "answer_3": "wrong",
        "question_1": "empty",
    }
    message = rows[("carol/01_fixture.ipynb", "answer_1")]["message"]
    assert "NameError" in message and "ZeroDivisionError" in message


def test_a_submission_with_no_instructor_notebook_is_an_error_and_a_summary_is_printed(grades):
    stdout, rows = grades
    assert rows[("dave/02_unknown.ipynb", "-")]["verdict"] == "error"
    assert (
        "alice/01_fixture.ipynb: 3 passed, 0 wrong, 0 empty, 0 error; 1 question(s) to grade "
        "by hand, 0 unanswered"
    ) in stdout
    assert "bob/01_fixture.ipynb: 0 passed, 2 wrong, 1 empty, 0 error" in stdout
    assert rows[("erin_01_fixture.ipynb", "answer_1")]["verdict"] == "passed"
    assert rows[("erin_01_fixture.ipynb", "answer_1")]["chapter"] == "01_fixture"


# ---------------------------------------------------------------------- the pieces
def test_grader_cells_go_back_after_their_check_form_cell(chapter):
    source, student = chapter
    instructor = nbformat.read(source / "01_fixture.ipynb", as_version=4)
    nb, inserted, missing = graded_notebook(student, instructor)
    assert missing == []
    for name, at in inserted.items():
        assert nb.cells[at - 1].source.startswith(f'check_form("{name}"')
        assert nb.cells[at].source.startswith(f"expected_{name[-1]} = ")
    assert len(nb.cells) == len(student.cells) + 3


def test_a_lost_check_form_cell_falls_back_to_the_answer_cell_or_is_missing(chapter):
    source, student = chapter
    instructor = nbformat.read(source / "01_fixture.ipynb", as_version=4)
    nb = fill(student, {})
    nb.cells = [c for c in nb.cells if 'check_form("answer_1"' not in c.source]
    nb.cells = [c for c in nb.cells if not c.source.startswith("answer_2")]
    nb.cells = [c for c in nb.cells if 'check_form("answer_2"' not in c.source]
    graded, inserted, missing = graded_notebook(nb, instructor)
    assert graded.cells[inserted["answer_1"] - 1].source.startswith("answer_1 = None")
    assert missing == ["answer_2"]


def test_cells_a_student_tags_grader_are_dropped_before_grading(chapter):
    source, student = chapter
    instructor = nbformat.read(source / "01_fixture.ipynb", as_version=4)
    nb = fill(student, {})
    nb.cells.append(_code('check("answer_1", 1, 1)', "grader"))
    graded, _, _ = graded_notebook(nb, instructor)
    assert all('check("answer_1", 1, 1)' != c.source for c in graded.cells)


def test_questions_and_summary():
    nb = nbformat.v4.new_notebook()
    nb.cells = [_markdown(QUESTION), _markdown("Because."), _markdown("More of the chapter.")]
    assert questions(nb) == {"question_1": ("to grade by hand", "Because.")}
    nb.cells[1].source = "*Your answer here.*"  # the chapter's text below is no answer
    assert questions(nb) == {"question_1": ("empty", "no answer written")}
    nb.cells = [_markdown(QUESTION), _code("x = 1")]
    assert questions(nb) == {"question_1": ("empty", "no answer written")}
    line = summary("a.ipynb", [Grade("a.ipynb", "a", "answer_1", "passed", "")])
    assert line == (
        "a.ipynb: 1 passed, 0 wrong, 0 empty, 0 error; 0 question(s) to grade by hand, 0 unanswered"
    )


def test_find_exercises_of_the_fixture():
    found = find_exercises(instructor_notebook())
    assert found.names == ["answer_1", "answer_2", "answer_3"]
    assert found.questions == {"question_1": 17}


@pytest.mark.parametrize(
    ("value", "bounds", "wrong"),
    [
        (True, {}, False),
        (3, {}, 4),
        (5, {"low": 0, "high": 5}, 4),
        (0.25, {"low": 0, "high": 1}, 1.0),
        (0.75, {"low": 0, "high": 1}, 0.0),
        (2.0, {}, 5.0),
        (0.5, {"high": 1.0}, -1.0),
        ("ria", {}, "ria_wrong"),
        ([0.2, 0.9], {"low": 0, "high": 1}, [1.0, 0.0]),
    ],
)
def test_wrong_like_keeps_the_form_and_changes_the_value(value, bounds, wrong):
    got = wrong_like(value, **bounds)
    assert got == wrong and type(got) is type(value)


def test_wrong_like_keeps_arrays_and_tensors():
    import numpy as np
    import torch

    array = wrong_like(np.array([-1.0, 0.5]), low=-2.0, high=2.0)
    assert array.dtype == np.float64 and array.tolist() == [2.0, -2.0]
    tensor = wrong_like(torch.zeros(2, 3, dtype=torch.float32))
    assert tensor.dtype == torch.float32 and tensor.shape == (2, 3) and bool((tensor == 1).all())
    with pytest.raises(TypeError, match="no wrong answer for a dict"):
        wrong_like({"a": 1})


# ---------------------------------------------------------------------- one real chapter
ROOT = Path(__file__).resolve().parents[1]
REAL_CHAPTER = "01_dynamics_families"
"""The chapter graded end to end: the fastest converted one at smoke scale (its instructor run
took 32 s against 35 s for chapter 2, on this book's 2-core machine under load)."""


def _bounds(source: str, name: str) -> dict:
    """The literal low/high of the check_form call of ``name`` in a cell."""
    for node in ast.walk(ast.parse(source)):
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "id", None) == "check_form"
            and node.args
            and getattr(node.args[0], "value", None) == name
        ):
            out = {}
            for keyword in node.keywords:
                if keyword.arg in ("low", "high"):
                    try:
                        out[keyword.arg] = ast.literal_eval(keyword.value)
                    except ValueError:
                        pass
            return out
    return {}


def _answers(instructor):
    """Each exercise's right answer (its solution cell, run unconditionally) and a wrong one of
    the same form (the solution, then wrong_like within the check_form's range)."""
    found = find_exercises(instructor)
    right, wrong = {}, {}
    for name in found.names:
        assigns = re.compile(rf"^\s*{name}\s*=", re.MULTILINE)
        solution = next(
            c.source
            for c in instructor.cells
            if "solution" in tags(c) and c.cell_type == "code" and assigns.search(c.source)
        )
        code = solution.replace("solutions_enabled()", "True")
        bounds = _bounds(instructor.cells[found.form_checks[name]].source, name)
        right[name] = code
        wrong[name] = (
            f"{code}\nfrom ria_core.teaching.grading import wrong_like\n"
            f"{name} = wrong_like({name}, **{bounds!r})"
        )
    return found, right, wrong


def _filled(student, answers, question_text):
    nb = nbformat.from_dict(student)
    for cell in nb.cells:
        for name, code in answers.items():  # the placeholder line, wherever it is in its cell
            placeholder = re.compile(rf"^{name}\s*=\s*None\b.*$", re.MULTILINE)
            if cell.cell_type == "code" and placeholder.search(cell.source):
                cell.source = placeholder.sub(lambda _, code=code: code, cell.source)
        if cell.source.strip() == "*Your answer here.*":
            cell.source = question_text
    return nb


@pytest.fixture(scope="module")
def real_grades(tmp_path_factory):
    """The real chapter's student edition, filled with the solutions, with wrong answers of the
    right form, and left empty, graded at smoke scale by the real command."""
    path = ROOT / "notebooks" / f"{REAL_CHAPTER}.ipynb"
    instructor = nbformat.read(path, as_version=4)
    student = student_notebook(instructor, path.name)  # a chapter in the old form fails here
    found, right, wrong = _answers(instructor)
    subs = tmp_path_factory.mktemp("real")
    _write(_filled(student, right, "Because it is."), subs / "right" / path.name)
    _write(_filled(student, wrong, "*Your answer here.*"), subs / "wrong" / path.name)
    _write(student, subs / "empty" / path.name)  # a learner's Run All before any answer
    env = {**os.environ, "RIA_SCALE": "smoke", "MPLBACKEND": "Agg"}
    env.pop("RIA_SOLUTIONS", None)
    out = subs / "grades.csv"
    command = [sys.executable, "-m", "ria_core.teaching.grading", str(subs)]
    command += ["--source", str(path.parent), "--out", str(out), "--timeout", "600"]
    command += ["--jobs", "2"]  # two kernels: the wall time of make unit on two cores
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr
    with out.open() as f:
        rows = list(csv.DictReader(f))
    return found, {(r["student_file"].split("/")[0], r["exercise"]): r for r in rows}


def test_a_real_chapter_grades_its_solutions_passed_and_wrong_answers_wrong(real_grades):
    found, rows = real_grades
    assert found.names, f"{REAL_CHAPTER} has no exercise in the graded form"
    for name in found.names:
        assert rows[("right", name)]["verdict"] == "passed", rows[("right", name)]["message"]
        assert rows[("wrong", name)]["verdict"] == "wrong", rows[("wrong", name)]["message"]
    for name in found.questions:
        assert rows[("right", name)]["verdict"] == "to grade by hand"
        assert rows[("wrong", name)]["verdict"] == "empty"


def test_a_real_chapter_runs_to_the_end_with_every_answer_empty(real_grades):
    """The student edition's Run All, before any answer: every check is reached and says
    empty (a later cell that needs an answer would stop it with an error)."""
    found, rows = real_grades
    assert {name: rows[("empty", name)]["verdict"] for name in found.names} == {
        name: "empty" for name in found.names
    }
