"""The pair checker fails on out-of-sync or unstripped notebooks, and passes on the repo's own."""

from pathlib import Path

import jupytext
import nbformat

from ria_core.notebook_pairs import check_folder, strip_outputs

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
