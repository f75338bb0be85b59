"""Check that every notebook in a folder is a jupytext pair in sync, with outputs stripped.

Run as ``python -m ria_core.teaching.notebook_pairs notebooks`` (``make pairs`` does). The ``.py``
percent file is what reviewers read; the ``.ipynb`` is what readers open. CI fails when the two
tell different stories or when an ``.ipynb`` was committed with outputs.

``--sync`` (``make sync``) brings each pair back in step. It does not trust modification times
(``jupytext --sync`` does, and a notebook touched after its ``.py`` was edited overwrites the
edit): the side whose cells differ from the last commit is the edited one and wins. When both
sides were edited, nothing of that pair is written and the message says how to choose
(``--from py`` or ``--from ipynb``, ``make sync FROM=py``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path
from typing import Literal

import nbformat


def _cells(nb: nbformat.NotebookNode) -> list[tuple[str, str]]:
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


def check_pair(py_path: Path) -> list[str]:
    """Return the problems of one pair (empty when the pair is in sync and clean)."""
    import jupytext

    ipynb_path = py_path.with_suffix(".ipynb")
    if not ipynb_path.exists():
        return [f"{py_path.name}: no paired {ipynb_path.name} (run `make sync`)"]
    problems = []
    from_py = jupytext.read(py_path, fmt="py:percent")
    from_ipynb = nbformat.read(ipynb_path, as_version=4)
    a, b = _cells(from_py), _cells(from_ipynb)
    if a != b:
        first = next(
            (i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), min(len(a), len(b))
        )
        problems.append(
            f"{py_path.name} and {ipynb_path.name} differ (cells: {len(a)} vs {len(b)}, "
            f"first difference at cell {first}); run `make sync`"
        )
    for i, cell in enumerate(from_ipynb.cells):
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count")):
            problems.append(f"{ipynb_path.name}: cell {i} has outputs; run `make sync` to strip")
            break
    return problems


def strip_outputs(ipynb_path: Path) -> None:
    """Remove outputs and execution counts from a notebook, in place."""
    nb = nbformat.read(ipynb_path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nbformat.write(nb, ipynb_path)


def _committed_cells(path: Path, fmt: str) -> list[tuple[str, str]] | None:
    """The cells of ``path`` as of git's HEAD, or None when git does not know the file."""
    import jupytext

    try:
        text = subprocess.run(
            ["git", "show", f"HEAD:./{path.name}"],
            cwd=path.parent,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return _cells(jupytext.reads(text, fmt=fmt))


def sync_pair(py_path: Path, source: Literal["py", "ipynb"] | None = None) -> str | None:
    """Write the edited side of one pair over the other and strip outputs.

    ``source`` forces the side that wins; by default it is the side whose cells differ from the
    last commit. Returns a problem message when the pair cannot be synced safely (both sides
    edited, or no commit to compare with), and None when it was synced or already in step.
    """
    import jupytext

    ipynb_path = py_path.with_suffix(".ipynb")
    from_py = jupytext.read(py_path, fmt="py:percent")
    if not ipynb_path.exists():
        jupytext.write(from_py, ipynb_path, fmt="ipynb")
        strip_outputs(ipynb_path)
        return None
    from_ipynb = nbformat.read(ipynb_path, as_version=4)
    py_cells, ipynb_cells = _cells(from_py), _cells(from_ipynb)
    if py_cells == ipynb_cells:
        strip_outputs(ipynb_path)
        return None
    if source is None:
        committed_py = _committed_cells(py_path, "py:percent")
        committed_ipynb = _committed_cells(ipynb_path, "ipynb")
        py_edited, ipynb_edited = py_cells != committed_py, ipynb_cells != committed_ipynb
        if py_edited and ipynb_edited:
            why = (
                "are not both in the last commit"
                if committed_py is None or committed_ipynb is None
                else "were both edited since the last commit"
            )
            return (
                f"{py_path.name} and {ipynb_path.name} differ and {why}; nothing written. "
                "Choose the side to keep: `make sync FROM=py` or `make sync FROM=ipynb`"
            )
        source = "ipynb" if ipynb_edited else "py"
    if source == "py":
        # Keep the notebook's metadata, take every cell's source from the .py.
        from_ipynb.cells = from_py.cells
        nbformat.write(from_ipynb, ipynb_path)
    else:
        jupytext.write(from_ipynb, py_path, fmt="py:percent")
    strip_outputs(ipynb_path)
    return None


def sync_folder(folder: Path, source: Literal["py", "ipynb"] | None = None) -> list[str]:
    """Sync every pair of ``folder`` (see :func:`sync_pair`); return the pairs left alone."""
    problems = []
    for py_path in sorted(folder.glob("*.py")):
        problem = sync_pair(py_path, source)
        if problem:
            problems.append(problem)
    return problems


def check_folder(folder: Path) -> list[str]:
    """Check every pair in ``folder``: each ``.py`` has an ``.ipynb`` twin and vice versa."""
    problems = []
    for py_path in sorted(folder.glob("*.py")):
        problems += check_pair(py_path)
    for ipynb_path in sorted(folder.glob("*.ipynb")):
        if not ipynb_path.with_suffix(".py").exists():
            problems.append(f"{ipynb_path.name}: no paired .py percent file")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--strip", action="store_true", help="strip outputs from every .ipynb")
    parser.add_argument(
        "--sync",
        action="store_true",
        help="write each pair's edited side over the other (the side changed since the last "
        "commit), then strip outputs",
    )
    parser.add_argument(
        "--from",
        dest="source",
        choices=["py", "ipynb"],
        help="with --sync: the side that wins for every pair that differs",
    )
    args = parser.parse_args(argv)
    if not args.folder.is_dir():
        print(f"not a folder: {args.folder}", file=sys.stderr)
        return 2
    if args.source and not args.sync:
        parser.error("--from needs --sync")
    problems = sync_folder(args.folder, args.source) if args.sync else []
    if args.strip:
        for ipynb_path in sorted(args.folder.glob("*.ipynb")):
            strip_outputs(ipynb_path)
    problems += check_folder(args.folder)
    for p in problems:
        print(p, file=sys.stderr)
    n = len(list(args.folder.glob("*.py")))
    print(f"notebook pairs: {n} checked, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
