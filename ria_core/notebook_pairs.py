"""Check that every notebook in a folder is a jupytext pair in sync, with outputs stripped.

Run as ``python -m ria_core.notebook_pairs notebooks`` (``make pairs`` does). The ``.py``
percent file is what reviewers read; the ``.ipynb`` is what readers open. CI fails when the two
tell different stories or when an ``.ipynb`` was committed with outputs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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
    args = parser.parse_args(argv)
    if not args.folder.is_dir():
        print(f"not a folder: {args.folder}", file=sys.stderr)
        return 2
    if args.strip:
        for ipynb_path in sorted(args.folder.glob("*.ipynb")):
            strip_outputs(ipynb_path)
    problems = check_folder(args.folder)
    for p in problems:
        print(p, file=sys.stderr)
    n = len(list(args.folder.glob("*.py")))
    print(f"notebook pairs: {n} checked, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
