"""The baselines chapter (book/baselines.md) states what the code does.

Its ``MethodSpec`` table (one column per method) must match ``ria_core.method.methods.METHODS``, and
its architecture table's parameter counts must be those of the models built from the
``ModelConfig`` defaults for the pendulum (ds = 3, da = 1).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ria_core.method.config import ModelConfig
from ria_core.method.factory import build_dynamics
from ria_core.method.methods import get_method

CHAPTER = Path(__file__).resolve().parents[1] / "book" / "baselines.md"
SPEC_COLUMNS = (
    "uses_context",
    "z_injection",
    "relation",
    "dist",
    "backward",
    "n_heads",
    "adapt_heads",
)


def _rows(text: str, first_cell: str) -> list[list[str]]:
    """Cells of the markdown table rows whose first cell matches ``first_cell`` (a regex)."""
    rows = []
    for line in text.splitlines():
        if not line.startswith("|"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if re.fullmatch(first_cell, cells[0]):
            rows.append(cells)
    return rows


def _cell_value(cell: str) -> str:
    """``"`late`"`` -> ``late``; ``"None (`late`)"`` -> ``None``."""
    return cell.split(" (")[0].strip("`")


def test_methodspec_table_matches_the_code() -> None:
    # One column per method (the header row), one row per MethodSpec field, so that the table
    # fits the page.
    text = CHAPTER.read_text(encoding="utf-8")
    (header,) = _rows(text, "field")
    names = [_cell_value(c) for c in header[1:]]
    assert {"pets", "cadm", "tmcl", "tmcl_no_adapt", "ria"} <= set(names)
    rows = _rows(text, r"`[a-z_]+`")
    assert [_cell_value(r[0]) for r in rows] == list(SPEC_COLUMNS)
    for row in rows:
        field = _cell_value(row[0])
        for name, cell in zip(names, row[1:], strict=True):
            spec = get_method(name)
            assert _cell_value(cell) == str(getattr(spec, field)), (name, field, cell)


@pytest.mark.parametrize(
    ("network", "method", "part"),
    [
        ("$g$, context encoder", "ria", "encoder"),
        ("$f$, PETS", "pets", "dynamics"),
        ("$f$, CaDM (`input`)", "cadm", "dynamics"),
        ("$f$, RIA (`late`)", "ria", "dynamics"),
        ("$f$, TMCL", "tmcl", "dynamics"),
        ("$b$, CaDM's backward model", "cadm", "backward_model"),
        ("$h$, relational head (`concat`, the paper's)", "ria", "head"),
        ("$h$, `symmetric` (this book's variant)", "ria_symmetric", "head"),
    ],
)
def test_architecture_table_parameter_counts(network: str, method: str, part: str) -> None:
    rows = _rows(CHAPTER.read_text(encoding="utf-8"), re.escape(network))
    assert len(rows) == 1, f"no single row {network!r} in {CHAPTER.name}"
    stated = int(rows[0][-1].replace(",", ""))
    model = build_dynamics(3, 1, ModelConfig(), get_method(method))
    actual = sum(p.numel() for p in getattr(model, part).parameters())
    assert stated == actual, f"{network}: the chapter says {stated}, the model has {actual}"
