"""Every notebook is a chapter of the book, so the smoke book build executes every notebook.

``make test`` executes the notebooks once, in the smoke book build (``make book-smoke``, with
``-W``: a cell that raises fails the build); there is no separate nbmake pass. The book builds
only the files of its table of contents (``only_build_toc_files``), so a notebook missing from
``book/_toc.yml`` would not run at all. This test keeps the two lists equal.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _toc_files() -> set[str]:
    text = (ROOT / "book" / "_toc.yml").read_text()
    return {m.group(1) for m in re.finditer(r"^\s*(?:-\s*)?(?:file|root):\s*(\S+)", text, re.M)}


def test_every_notebook_is_in_the_table_of_contents():
    notebooks = {f"notebooks/{p.stem}" for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert notebooks, "no notebooks found"
    missing = sorted(notebooks - _toc_files())
    assert not missing, f"not in book/_toc.yml, so never executed by make test: {missing}"


def test_every_chapter_of_the_table_of_contents_exists():
    book = ROOT / "book"
    absent = [
        f
        for f in sorted(_toc_files())
        if not any((book / f"{f}{ext}").exists() for ext in (".md", ".ipynb"))
    ]
    assert not absent, f"book/_toc.yml names files that do not exist: {absent}"


def test_the_smoke_build_fails_on_a_cell_error():
    """The smoke build is a notebook test only while warnings are fatal and errors not allowed."""
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^BOOK_FLAGS := .*-W", makefile, re.M), "BOOK_FLAGS must contain -W"
    config = (ROOT / "book" / "_config.yml").read_text()
    assert re.search(r"^\s*allow_errors:\s*false\s*$", config, re.M)
    # Cache mode reads the notebooks that ria_core.teaching.book_runs executed before the build;
    # make empties the cache first, so the build still executes (or reads freshly executed) every
    # one.
    assert re.search(r"^\s*execute_notebooks:\s*cache\s*$", config, re.M)
    smoke = makefile[makefile.index("book-smoke: $(STAMP)") :].split("\n\n")[0]
    assert "rm -rf book/_build/smoke" in smoke and "--cache $(SMOKE_CACHE)" in smoke
    assert "SMOKE_CACHE := book/_build/smoke/" in makefile


def test_a_notebook_that_fails_before_the_build_fails_the_build(tmp_path):
    """A notebook that raises is left out of the cache by the pre-execution, so Jupyter Book
    executes it itself and, with -W, fails: the smoke build stays a notebook test."""
    import subprocess
    import sys

    import nbformat

    from ria_core.teaching.book_runs import execute_notebooks

    book = tmp_path / "book"
    book.mkdir()
    config = (ROOT / "book" / "_config.yml").read_text()
    execute = config[config.index("execute:") :].split("\n\n")[0]
    (book / "_config.yml").write_text(f"title: t\nonly_build_toc_files: true\n{execute}\n")
    (book / "_toc.yml").write_text("format: jb-book\nroot: bad\n")
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    nb.cells = [nbformat.v4.new_markdown_cell("# Bad"), nbformat.v4.new_code_cell("1 / 0")]
    nbformat.write(nb, book / "bad.ipynb")
    cache = book / "_build" / ".jupyter_cache"
    assert execute_notebooks([book / "bad.ipynb"], cache, jobs=1) == {str(book / "bad.ipynb"): None}
    jb = Path(sys.executable).parent / "jupyter-book"
    done = subprocess.run(
        [str(jb), "build", str(book), "-W", "-n", "--keep-going"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode != 0
    assert "Executing notebook failed" in done.stdout + done.stderr
