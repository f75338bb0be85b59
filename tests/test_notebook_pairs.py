"""The pair checker fails on out-of-sync or unstripped notebooks, and passes on the repo's own."""

from pathlib import Path

import jupytext
import nbformat

from ria_core.teaching.notebook_pairs import check_folder, strip_outputs, sync_folder

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"

PY = """# %% [markdown]
# # Title

# %%
x = 1
"""


def _pair(folder: Path) -> tuple[Path, Path]:
    py = folder / "nb.py"
    py.write_text(PY)
    nb = jupytext.reads(PY, fmt="py:percent")
    ipynb = folder / "nb.ipynb"
    nbformat.write(nb, ipynb)
    return py, ipynb


def test_in_sync_pair_passes(tmp_path):
    _pair(tmp_path)
    assert check_folder(tmp_path) == []


def test_changed_py_fails(tmp_path):
    py, _ = _pair(tmp_path)
    py.write_text(PY.replace("x = 1", "x = 2"))
    assert any("differ" in p for p in check_folder(tmp_path))


def test_outputs_fail_until_stripped(tmp_path):
    _, ipynb = _pair(tmp_path)
    nb = nbformat.read(ipynb, as_version=4)
    nb.cells[1].outputs = [nbformat.v4.new_output("stream", text="1")]
    nb.cells[1].execution_count = 1
    nbformat.write(nb, ipynb)
    assert any("outputs" in p for p in check_folder(tmp_path))
    strip_outputs(ipynb)
    assert check_folder(tmp_path) == []


def test_missing_twin_fails(tmp_path):
    (tmp_path / "lonely.py").write_text(PY)
    assert any("no paired" in p for p in check_folder(tmp_path))


def test_repository_notebooks_are_in_sync():
    assert check_folder(NOTEBOOKS) == []


def _committed_pair(folder: Path) -> tuple[Path, Path]:
    """A pair committed to a fresh git repository, so sync can tell which side was edited."""
    import subprocess

    py, ipynb = _pair(folder)
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(folder)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "pair"], check=True)
    return py, ipynb


def _code_of(ipynb: Path) -> str:
    return nbformat.read(ipynb, as_version=4).cells[1].source


def test_sync_takes_the_edited_py_even_when_the_notebook_is_newer(tmp_path):
    py, ipynb = _committed_pair(tmp_path)
    py.write_text(PY.replace("x = 1", "x = 2"))
    ipynb.touch()  # jupytext --sync would now take the notebook and lose the edit
    assert sync_folder(tmp_path) == []
    assert _code_of(ipynb) == "x = 2"
    assert "x = 2" in py.read_text()
    assert check_folder(tmp_path) == []


def test_sync_takes_the_edited_notebook_and_strips_it(tmp_path):
    py, ipynb = _committed_pair(tmp_path)
    nb = nbformat.read(ipynb, as_version=4)
    nb.cells[1].source = "x = 3"
    nb.cells[1].outputs = [nbformat.v4.new_output("stream", text="3")]
    nbformat.write(nb, ipynb)
    assert sync_folder(tmp_path) == []
    assert "x = 3" in py.read_text()
    assert check_folder(tmp_path) == []


def test_sync_refuses_when_both_sides_changed_until_told(tmp_path):
    py, ipynb = _committed_pair(tmp_path)
    py.write_text(PY.replace("x = 1", "x = 2"))
    nb = nbformat.read(ipynb, as_version=4)
    nb.cells[1].source = "x = 3"
    nbformat.write(nb, ipynb)
    (problem,) = sync_folder(tmp_path)
    assert "both edited" in problem and "FROM=py" in problem
    assert "x = 2" in py.read_text() and _code_of(ipynb) == "x = 3"  # nothing written
    assert sync_folder(tmp_path, source="ipynb") == []
    assert "x = 3" in py.read_text()
    assert check_folder(tmp_path) == []


def test_sync_writes_a_missing_notebook(tmp_path):
    (tmp_path / "new.py").write_text(PY)
    assert sync_folder(tmp_path) == []
    assert check_folder(tmp_path) == []
