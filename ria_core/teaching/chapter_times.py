"""The chapter card: how long a chapter takes to read, and how long it took to execute.

Every main-path chapter opens with ``chapter_card("NN_name")``, which displays one Markdown line:

- **Reading time**, estimated from the chapter's own source (``notebooks/NN_name.py``): its
  prose at :data:`WORDS_PER_MINUTE` words a minute, plus :data:`MINUTES_PER_CODE_CELL` minute for
  each code cell the book shows open (to read it, run it and look at its output; a cell
  collapsed whole, ``hide-cell``, is skipped on a first reading and not counted). Prose is the
  markdown cells' words as :func:`prose_words` counts them (the same count that
  ``bench/page_metrics.py`` makes of a built page), leaving out what a first reading skips:
  collapsed boxes (``:class: dropdown``), cells removed from the page (``remove-cell``), the
  model answers and solutions (``solution``) and the graders' cells (``grader``).
- **Execution time**, measured: the seconds the chapter's notebook took to execute in a book
  build, stored in ``book/chapter_times.json`` by

      python -m ria_core.teaching.chapter_times --record CACHE_OR_BUILD_DIR --run-cache empty

  which reads the execution times that jupyter-cache kept for each notebook
  (:mod:`ria_core.teaching.book_runs` executes the notebooks into the build's cache, and the
  build's execution-statistics page reads the same records). ``--run-cache empty`` records a
  *first run* (the run cache, ``RIA_CACHE_DIR``, was empty when the build started, so the book's
  shared models were trained in that build); ``--run-cache filled`` a *cached run* (the
  trained models were already there and were only loaded). A chapter with no record displays
  "not measured yet": the card never shows a number that no build measured.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import re
import subprocess
from collections.abc import Iterable
from pathlib import Path

WORDS_PER_MINUTE = 180
"""Reading speed for this book's prose (technical text with equations: slower than the ~240
words a minute of plain English)."""

MINUTES_PER_CODE_CELL = 1.0
"""Minutes to read, run and look at one code cell's output."""

RUN_CACHES = ("empty", "filled")
"""What the run cache held when a recorded build started: ``empty`` (a first run, the models
trained in the build) or ``filled`` (a cached run, the models only loaded)."""

_SKIPPED_TAGS = frozenset({"remove-cell", "solution", "grader"})

_REPO = Path(__file__).resolve().parents[2]


def _checkout() -> Path:
    """The checkout the chapters run in: the one above the working folder when a chapter runs
    in ``notebooks/`` (or ``book/notebooks``), else the one this package was installed from."""
    for folder in (Path.cwd(), *Path.cwd().parents):
        if (folder / "book" / "_toc.yml").is_file() and (folder / "notebooks").is_dir():
            return folder
    return _REPO


def default_times_file() -> Path:
    """``book/chapter_times.json`` of this checkout."""
    return _checkout() / "book" / "chapter_times.json"


def default_notebooks() -> Path:
    """``notebooks/`` of this checkout (where the chapters' ``.py`` sources live)."""
    return _checkout() / "notebooks"


# --- counting prose -------------------------------------------------------------------------

_WORD = re.compile(r"[^\W_]+(?:['’.,\-][^\W_]+)*")
_MATH = re.compile(r"\$\$.*?\$\$|\\\[.*?\\\]|\\\(.*?\\\)|\$[^$\n]+\$", re.S)
_ROLE = re.compile(r"\{[\w:-]+\}`([^`]*)`")
_LINK = re.compile(r"\]\([^)]*\)")
_TAG = re.compile(r"<[^>]+>")
_INLINE_CODE = re.compile(r"`[^`\n]*`")


def prose_words(text: str) -> int:
    """Words of prose in ``text`` (Markdown, or the text of a rendered page).

    A formula (``$...$``, ``$$...$$``, ``\\(...\\)``, ``\\[...\\]``) and a piece of inline
    code count as one word each, whatever their length; a role's target (``{cite:t}`key```)
    counts as one word; link targets and HTML tags count as nothing. A word is a run of
    letters or digits, with inner apostrophes, hyphens, dots and commas ("don't", "k-means",
    "2,500", "e.g" each count once).
    """
    text = _MATH.sub(" x ", text)
    text = _ROLE.sub(" x ", text)
    text = _INLINE_CODE.sub(" x ", text)
    text = _LINK.sub("]", text)
    text = _TAG.sub(" ", text)
    return len(_WORD.findall(text))


_FENCE_OPEN = re.compile(r"^\s*(:{3,}|`{3,})\s*(\{[\w:-]+\})?(.*)$")


def markdown_prose(markdown: str, *, collapsed: bool = False) -> str:
    """The prose of a Markdown cell: without code fences, directive syntax, and (unless
    ``collapsed``) without the bodies of collapsed boxes (a directive with ``:class: dropdown``
    or a ``{dropdown}`` directive). A directive's title stays prose."""
    out: list[str] = []
    # Each open fence: (its marker, whether its body is kept, whether it is a code block).
    stack: list[tuple[str, bool, bool]] = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        keep = all(k for _, k, _ in stack)
        inside_code = any(c for _, _, c in stack)
        m = _FENCE_OPEN.match(line)
        if m and stack and m.group(1) == stack[-1][0] and not m.group(2) and not m.group(3).strip():
            stack.pop()
            i += 1
            continue
        if m and not inside_code:
            marker, directive, rest = m.group(1), m.group(2), m.group(3)
            options: list[str] = []
            j = i + 1
            while j < len(lines) and re.match(r"^\s*:[\w-]+:", lines[j]):
                options.append(lines[j])
                j += 1
            is_code = marker.startswith("`") and (
                directive is None or directive.strip("{}") in ("code-cell", "code", "code-block")
            )
            dropdown = directive == "{dropdown}" or any(
                "dropdown" in o for o in options if re.match(r"^\s*:class:", o)
            )
            if keep and not is_code and rest.strip():
                out.append(rest)  # a directive's title
            stack.append((marker, keep and not is_code and (collapsed or not dropdown), is_code))
            i = j
            continue
        if keep and not inside_code:
            out.append(line)
        i += 1
    return "\n".join(out)


# --- reading time of a chapter --------------------------------------------------------------


def chapter_source(stem: str, notebooks: Path | None = None) -> Path:
    """The ``.py`` source of chapter ``stem`` (e.g. ``"07_cluster_analysis"``)."""
    path = Path(notebooks or default_notebooks()) / f"{stem}.py"
    if not path.is_file():
        raise FileNotFoundError(f"no chapter source {path.name} in {path.parent}")
    return path


def reading_counts(stem: str, notebooks: Path | None = None) -> dict[str, int]:
    """Words of prose (collapsed boxes left out), words in collapsed boxes, and the code cells
    the book shows open (not ``hide-cell``), of chapter ``stem``."""
    import jupytext

    nb = jupytext.read(chapter_source(stem, notebooks))
    words = collapsed = code = 0
    for cell in nb.cells:
        tags = set(cell.get("metadata", {}).get("tags", []))
        if tags & _SKIPPED_TAGS:
            continue
        if cell.cell_type == "markdown":
            main = prose_words(markdown_prose(cell.source))
            words += main
            collapsed += prose_words(markdown_prose(cell.source, collapsed=True)) - main
        elif cell.cell_type == "code" and "hide-cell" not in tags:
            code += 1
    return {"words": words, "collapsed_words": collapsed, "code_cells": code}


def reading_minutes(counts: dict[str, int]) -> int:
    """Minutes to read a chapter: its words at :data:`WORDS_PER_MINUTE` plus
    :data:`MINUTES_PER_CODE_CELL` per code cell, rounded up to a whole minute (at least 1)."""
    minutes = counts["words"] / WORDS_PER_MINUTE + counts["code_cells"] * MINUTES_PER_CODE_CELL
    return max(1, math.ceil(minutes))


# --- measured execution times ---------------------------------------------------------------


def load_times(path: Path | None = None) -> dict:
    """The recorded execution times (``book/chapter_times.json``); an empty record if the file
    does not exist yet."""
    path = Path(path or default_times_file())
    if not path.is_file():
        return {"chapters": {}}
    data = json.loads(path.read_text())
    data.setdefault("chapters", {})
    return data


def format_seconds(seconds: float) -> str:
    """``"45 s"``, ``"3 min 05 s"`` or ``"1 h 02 min"``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


def execution_text(stem: str, times: dict | None = None) -> str:
    """What the card says of chapter ``stem``'s execution time: each recorded run (first and
    cached) with its scale, or "not measured yet"."""
    times = load_times() if times is None else times
    entry = times.get("chapters", {}).get(stem, {})
    parts = []
    for run_cache, label in (("empty", "first run"), ("filled", "cached run")):
        rec = entry.get(run_cache)
        if rec is None:
            continue
        parts.append(f"{format_seconds(rec['seconds'])} ({label}, {rec.get('scale')} scale)")
    return ", ".join(parts) if parts else "not measured yet"


def card_text(stem: str, notebooks: Path | None = None, times: dict | None = None) -> str:
    """The chapter card's Markdown line for chapter ``stem``. Where the chapter's source is
    not at hand (a notebook copied out of its checkout), the reading time says so instead of
    failing the chapter's first cell."""
    try:
        counts = reading_counts(stem, notebooks)
    except FileNotFoundError:
        reading = "not estimated here (the chapter's .py source is not beside this notebook)"
    else:
        extra = (
            f"; {counts['collapsed_words']:,} more in collapsed boxes"
            if counts["collapsed_words"]
            else ""
        )
        reading = (
            f"about {reading_minutes(counts)} min "
            f"({counts['words']:,} words, {counts['code_cells']} code cells{extra})"
        )
    return f"**Reading time:** {reading}. **Execution time:** {execution_text(stem, times)}."


def chapter_card(stem: str, notebooks: Path | None = None, times: dict | None = None) -> None:
    """Display the chapter card of chapter ``stem`` (Markdown; :func:`card_text` gives it as
    text). It returns None, so that a cell ending with the call shows the card only, not its
    text a second time.

    ``notebooks`` (default: this checkout's ``notebooks/``) holds the chapter's ``.py``;
    ``times`` (default: ``book/chapter_times.json``) the measured execution times.
    """
    from IPython.display import Markdown, display

    display(Markdown(card_text(stem, notebooks, times)))


def book_chapters(toc: Path | None = None) -> list[str]:
    """The numbered chapters (``notebooks/NN_name``) of ``book/_toc.yml``, in the book's
    order: the main path and the extenders' chapters, not the research record."""
    import yaml

    toc = Path(toc or _checkout() / "book" / "_toc.yml")
    found: list[str] = []

    def walk(node) -> None:
        if isinstance(node, dict):
            file = str(node.get("file", ""))
            stem = Path(file).name
            if file.startswith("notebooks/") and re.match(r"^\d\d_", stem):
                found.append(stem)
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(yaml.safe_load(toc.read_text()))
    return found


def chapter_title(stem: str, notebooks: Path | None = None) -> str:
    """The chapter's title: the first ``# `` heading of its source."""
    for line in chapter_source(stem, notebooks).read_text().splitlines():
        if line.startswith("# # "):
            return line[4:].strip()
    return stem


def times_table(stems: Iterable[str] | None = None, notebooks: Path | None = None, times=None):
    """One row per chapter (default: :func:`book_chapters`): its title, reading time, and its
    recorded execution times on a first and on a cached run ("not measured yet" where no
    build recorded one). A pandas DataFrame indexed by chapter stem."""
    import pandas as pd

    times = load_times() if times is None else times
    rows = {}
    for stem in book_chapters() if stems is None else stems:
        entry = times.get("chapters", {}).get(stem, {})
        row = {
            "chapter": chapter_title(stem, notebooks),
            "reading (min)": reading_minutes(reading_counts(stem, notebooks)),
        }
        for run_cache, label in (("empty", "first run"), ("filled", "cached run")):
            rec = entry.get(run_cache)
            row[label] = (
                "not measured yet"
                if rec is None
                else f"{format_seconds(rec['seconds'])} ({rec['scale']} scale)"
            )
        rows[stem] = row
    return pd.DataFrame.from_dict(rows, orient="index")


# --- recording a build's times --------------------------------------------------------------


def _cache_folder(source: Path) -> Path:
    """The jupyter-cache folder at or under ``source`` (a cache, or a build folder)."""
    source = Path(source)
    if (source / "global.db").is_file():
        return source
    for candidate in sorted(source.rglob("global.db")):
        if ".jupyter_cache" in candidate.parts:
            return candidate.parent
    raise FileNotFoundError(f"no jupyter-cache (global.db) at or under {source}")


def cached_seconds(source: Path) -> dict[str, float]:
    """Per notebook stem, the execution seconds a jupyter-cache recorded (the newest record of
    each notebook). ``source`` is the cache folder or a folder above it (a build folder)."""
    from jupyter_cache import get_cache

    store = get_cache(str(_cache_folder(source)))
    found: dict[str, tuple[_dt.datetime, float]] = {}
    for record in store.list_cache_records():
        seconds = (record.data or {}).get("execution_seconds")
        if seconds is None:
            continue
        stem = Path(record.uri).stem
        if stem not in found or record.created > found[stem][0]:
            found[stem] = (record.created, float(seconds))
    return {stem: s for stem, (_, s) in sorted(found.items())}


def processor() -> str:
    """The processor's model name (``lscpu``), or ``"unknown"``."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def current_commit() -> str:
    """The checkout's commit (short), with ``+dirty`` when the tree has changes."""
    try:
        head = subprocess.run(
            ["git", "-C", str(_REPO), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(_REPO), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def record(
    seconds: dict[str, float],
    run_cache: str,
    *,
    scale: str = "book",
    commit: str | None = None,
    cpu: str | None = None,
    path: Path | None = None,
    only: Iterable[str] | None = None,
) -> dict:
    """Store ``seconds`` (per chapter stem) in the times file as runs with the run cache
    ``run_cache`` (one of :data:`RUN_CACHES`), with the scale, commit and processor; other
    chapters' and other runs' entries are kept. Returns the whole record written."""
    if run_cache not in RUN_CACHES:
        raise ValueError(f"run_cache must be one of {RUN_CACHES}, got {run_cache!r}")
    path = Path(path or default_times_file())
    data = load_times(path)
    entry = {
        "scale": scale,
        "commit": commit or current_commit(),
        "processor": cpu or processor(),
        "recorded": _dt.date.today().isoformat(),
    }
    wanted = set(only) if only is not None else None
    for stem, s in seconds.items():
        if wanted is not None and stem not in wanted:
            continue
        data["chapters"].setdefault(stem, {})[run_cache] = {"seconds": round(s, 1), **entry}
    data["chapters"] = dict(sorted(data["chapters"].items()))
    data["about"] = (
        "Seconds each chapter's notebook took to execute in a book build; written by "
        "python -m ria_core.teaching.chapter_times --record. 'empty': a first run (the run "
        "cache was empty when the build started); 'filled': a cached run (models only loaded)."
    )
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    return data


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--record",
        type=Path,
        required=True,
        metavar="CACHE_OR_BUILD_DIR",
        help="a build's jupyter-cache, or a folder above it (e.g. book/_build)",
    )
    p.add_argument(
        "--run-cache",
        choices=RUN_CACHES,
        required=True,
        help="what RIA_CACHE_DIR held when the build started: empty (a first run) or filled",
    )
    p.add_argument("--scale", default="book", help="the build's RIA_SCALE (default book)")
    p.add_argument("--out", type=Path, default=None, help="default book/chapter_times.json")
    args = p.parse_args(argv)
    seconds = cached_seconds(args.record)
    if not seconds:
        p.error(f"no execution times in the jupyter-cache under {args.record}")
    record(seconds, args.run_cache, scale=args.scale, path=args.out)
    for stem, s in seconds.items():
        print(f"{stem}: {format_seconds(s)} ({args.run_cache} run cache, {args.scale} scale)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
