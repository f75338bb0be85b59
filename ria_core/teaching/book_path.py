"""The learner's path through the book, with each chapter's time, for the introduction page.

For builders of the book: :func:`path_markdown` makes the introduction's table of the main path
(each chapter, its reading time as its chapter card estimates it, and its execution time
measured at the book scale, from ``book/chapter_times.json``). The introduction is plain
Markdown, so the table is written into it between two markers by

    python -m ria_core.teaching.book_path book/intro.md

and ``tests/test_book_path.py`` fails when the table there differs from what this module
makes now (rerun the command after a chapter's prose or a recorded time changes).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ria_core.teaching import chapter_times

MAIN_PATH: tuple[str, ...] = (
    "intro",
    "notebooks/01_dynamics_families",
    "notebooks/02_causal_graph",
    "notebooks/03_cde_acde",
    "notebooks/04_relation_loss_and_mi",
    "notebooks/05_training",
    "baselines",
    "notebooks/06_planning",
    "notebooks/07_cluster_analysis",
    "notebooks/08_findings",
)
"""The main path's pages, as ``book/_toc.yml`` names them, in reading order."""

START, END = "<!-- book-path:start -->", "<!-- book-path:end -->"
"""The markers between which :func:`write_path` puts the table."""

_BOOK = Path(__file__).resolve().parents[2] / "book"


def reading_minutes(doc: str, book: Path | None = None) -> int:
    """Minutes to read page ``doc``, as its chapter card counts them (a ``.md`` page without
    code cells: its prose words, collapsed boxes left out)."""
    book = Path(book or _BOOK)
    if doc.startswith("notebooks/"):
        counts = chapter_times.reading_counts(doc.split("/", 1)[1], book / "notebooks")
        return chapter_times.reading_minutes(counts)
    text = (book / f"{doc}.md").read_text()
    words = chapter_times.prose_words(chapter_times.markdown_prose(text))
    return max(1, math.ceil(words / chapter_times.WORDS_PER_MINUTE))


def path_markdown(book: Path | None = None, times: dict | None = None) -> str:
    """The main path as a Markdown table: page, reading time, execution time, and the total
    reading time under it."""
    book = Path(book or _BOOK)
    times = chapter_times.load_times(book / "chapter_times.json") if times is None else times
    lines = [
        "| Page | Reading (min) | Execution at the book scale |",
        "| --- | ---: | --- |",
    ]
    total = 0
    for doc in MAIN_PATH:
        minutes = reading_minutes(doc, book)
        total += minutes
        if doc.startswith("notebooks/"):
            execution = chapter_times.execution_text(doc.split("/", 1)[1], times)
        else:
            execution = "no code"
        lines.append(f"| {{doc}}`{doc}` | {minutes} | {execution} |")
    lines.append("")
    lines.append(
        f"Reading the main path takes about {total} minutes by these estimates, running the "
        "cells included."
    )
    return "\n".join(lines)


def write_path(page: Path, book: Path | None = None) -> bool:
    """Put :func:`path_markdown` between the markers of ``page``; return whether it changed."""
    text = page.read_text()
    if START not in text or END not in text:
        raise ValueError(f"{page.name} has no {START} ... {END} block")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{START}\n{path_markdown(book)}\n{END}{tail}"
    page.write_text(new)
    return new != text


def current_block(page: Path) -> str:
    """The text between the markers of ``page`` (without the markers and the newlines
    around them)."""
    text = page.read_text()
    return text.split(START, 1)[1].split(END, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("page", type=Path, help="the page to write the table into (book/intro.md)")
    args = parser.parse_args(argv)
    changed = write_path(args.page, args.page.parent)
    print(f"{args.page}: {'updated' if changed else 'unchanged'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
