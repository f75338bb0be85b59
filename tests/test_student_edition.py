"""The student edition of the book's real notebooks holds no solution, and each chapter is in the
exercise convention of :mod:`ria_core.teaching.exercises`: the solutions collapse in the book
(``hide-input``), the grader cells leave it (``remove-cell``), the model answers are dropdowns.

One test per notebook and property, so that a chapter not yet converted fails by name."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest
import yaml

from ria_core.teaching.student_edition import (
    CHECK_CALL,
    EXPECTED_NAME,
    QUESTION_HEADING,
    REMOVED_TAGS,
    find_exercises,
    student_notebook,
    tags,
    write_student_edition,
)

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NAMES = [path.stem for path in NOTEBOOKS]


def _read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)


def _main_path() -> list[str]:
    """The notebooks of the book's main path: every part of book/_toc.yml but the research
    record and the reference parts."""
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    names = []
    for part in toc["parts"]:
        if part["caption"] in ("Research record", "Reference", "API reference"):
            continue
        for chapter in part["chapters"]:
            if chapter["file"].startswith("notebooks/"):
                names.append(chapter["file"].removeprefix("notebooks/"))
    return names


def _solution_lines(nb: nbformat.NotebookNode) -> set[str]:
    """The lines of the solution and grader cells that no visible cell also holds."""
    visible = {
        line.strip()
        for cell in nb.cells
        if not any(t in REMOVED_TAGS for t in tags(cell))
        for line in cell.source.splitlines()
    }
    hidden = set()
    for cell in nb.cells:
        if any(t in REMOVED_TAGS for t in tags(cell)):
            for line in cell.source.splitlines():
                line = line.strip()
                if len(line) > 3 and not line.startswith("#") and line not in visible:
                    hidden.add(line)
    return hidden


@pytest.mark.parametrize("name", NAMES)
def test_the_student_edition_of_each_notebook_holds_no_solution(name):
    """Fails, naming the cell, for a chapter still in the old form (a visible check())."""
    nb = _read(name)
    student = student_notebook(nb, f"{name}.ipynb")
    assert not [c for c in student.cells if any(t in REMOVED_TAGS for t in tags(c))]
    every = [c.source for c in student.cells if c.cell_type == "code"]
    assert not [s for s in every if EXPECTED_NAME.search(s) or CHECK_CALL.search(s)]
    lines = {line.strip() for c in student.cells for line in c.source.splitlines()}
    leaked = sorted(_solution_lines(nb) & lines)
    assert leaked == [], f"solution lines in the student edition of {name}: {leaked[:3]}"
    assert all(not c.get("outputs") for c in student.cells if c.cell_type == "code")
    assert student.cells[0].source.startswith(f"> **Student edition of {name}.ipynb.**")


@pytest.mark.parametrize("name", NAMES)
def test_solutions_collapse_graders_leave_the_book_and_model_answers_are_dropdowns(name):
    nb = _read(name)
    for index, cell in enumerate(nb.cells):
        where = f"{name}, cell {index}"
        if "grader" in tags(cell):
            assert cell.cell_type == "code" and "remove-cell" in tags(cell), where
        elif "solution" in tags(cell) and cell.cell_type == "code":
            assert {"hide-input", "hide-cell", "remove-cell"} & set(tags(cell)), where
            assert "solutions_enabled()" in cell.source, f"{where}: runs only with solutions"
        elif "solution" in tags(cell):
            assert ":class: dropdown" in cell.source, f"{where}: model answer not a dropdown"


@pytest.mark.parametrize("name", NAMES)
def test_exercises_and_questions_are_numbered_without_gaps(name):
    found = find_exercises(_read(name))
    exercises = [int(n.removeprefix("answer_")) for n in found.names]
    questions = sorted(int(n.removeprefix("question_")) for n in found.questions)
    together = sorted(exercises + questions)
    separate = exercises == list(range(1, len(exercises) + 1)) and questions == list(
        range(1, len(questions) + 1)
    )
    shared = together == list(range(1, len(together) + 1))
    assert separate or shared, f"{name}: exercises {exercises}, questions {questions}"


@pytest.mark.parametrize("name", [n for n in _main_path() if n in NAMES] or ["none"])
def test_each_main_path_chapter_asks_an_interpretation_question_with_a_model_answer(name):
    nb = _read(name)
    asked = [i for i, c in enumerate(nb.cells) if QUESTION_HEADING.search(c.source)]
    assert asked, f"{name} asks no interpretation question"
    for at in asked:
        following = nb.cells[at + 1 : at + 4]
        assert any("solution" in tags(c) and "Model answer" in c.source for c in following), (
            f"{name}, cell {at}: the question has no model answer (a markdown cell tagged solution)"
        )


def test_the_main_path_notebooks_exist():
    assert set(_main_path()) <= set(NAMES), sorted(set(_main_path()) - set(NAMES))


def test_the_command_writes_the_whole_folder_or_nothing(tmp_path):
    """``make student`` on the real folder: every notebook written, or a refusal that names each
    notebook in the old form (this test accepts either; the tests above say which chapters)."""
    try:
        written = write_student_edition(ROOT / "notebooks", tmp_path / "student")
    except ValueError as err:
        named = set(re.findall(r"^(\S+)\.ipynb, cell", str(err), re.MULTILINE))
        assert named and named <= set(NAMES)
        assert not (tmp_path / "student").exists()
    else:
        assert sorted(p.name for p in written) == [p.name for p in NOTEBOOKS]
