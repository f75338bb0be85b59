"""Per page of a built book: words of prose, tables, figures, captioned figures, alt texts.

    .venv/bin/python bench/page_metrics.py book/_build/html --label after

reads every page of a built book's HTML (``book/_build/html``, or a smoke build's
``book/_build/smoke/_build/html``), prints one row per page and writes
``bench/results/page_metrics-<label>.json``. Per page, from its article only (the navigation,
sidebars, header and footer left out):

- ``words``: prose, counted by :func:`ria_core.teaching.chapter_times.prose_words` (the count
  the chapter card uses), without code (cells' inputs, code blocks), text outputs (printed
  ``pre`` blocks) and tables; a formula counts as one word. Markdown that a cell displays
  counts, and so do captions.
- ``main_words``: the same without the bodies of collapsed boxes (dropdown admonitions) and of
  hidden cells, that is the prose a first reading meets;
- ``sentences`` and ``words_per_sentence`` of that main prose;
- ``tables``; ``figures`` (images and interactive plots); ``captioned`` (figures inside a
  ``<figure>`` with a caption); ``alt`` (images with an alt text that is not the file's name).
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import subprocess
import sys
from pathlib import Path

from bs4 import BeautifulSoup

from ria_core.teaching.chapter_times import prose_words

SKIPPED = ("genindex.html", "search.html", "py-modindex.html")
SKIPPED_DIRS = ("_static", "_sources", "_modules", "_images", "_sphinx_design_static")
_SENTENCE_END = re.compile(r"[.!?](?=\s+[\"'(\[]?[A-Z0-9])|[.!?]\s*$")


def article(soup: BeautifulSoup):
    """The page's article (its content without navigation)."""
    for selector in ("article.bd-article", "div.bd-article", "main", "div[role=main]", "body"):
        found = soup.select_one(selector)
        if found is not None:
            return found
    return soup


def _prose_text(node, *, main: bool) -> str:
    node = copy.copy(node)
    drop = [
        "script",
        "style",
        "nav",
        "table",
        "pre",
        "div.highlight",
        "div.cell_input",
        "a.headerlink",
        "div.prev-next-area",
        "div.footer-article-items",
        "div.toctree-wrapper",
        "img",
        "svg",
        "button",
        "summary",  # "Show code cell source" and the like: labels, not prose
    ]
    if main:
        # Collapsed boxes keep their title (what a first reading sees), hidden cells go.
        for box in node.select("div.dropdown, details"):
            for child in list(box.children):
                classes = getattr(child, "get", lambda *_: None)("class") or []
                if "admonition-title" not in classes:
                    child.extract()
        drop += ["div.tag_hide-cell", "div.tag_hide-output", "div.tag_remove-cell"]
    for selector in drop:
        for el in node.select(selector):
            el.decompose()
    for el in node.select(".math"):
        el.replace_with(" x ")
    return node.get_text(" ")


def _meaningful_alt(img) -> bool:
    alt = (img.get("alt") or "").strip()
    if not alt:
        return False
    src = Path(img.get("src") or "").name
    return alt not in (src, Path(src).stem) and not re.search(r"\.(png|svg|jpe?g|gif)$", alt)


def page_metrics(path: Path) -> dict:
    """The metrics of one HTML page (see the module's docstring)."""
    soup = BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")
    body = article(soup)
    main_text = _prose_text(body, main=True)
    sentences = len(_SENTENCE_END.findall(main_text))
    main_words = prose_words(main_text)
    images = [img for img in body.select("img") if "logo" not in " ".join(img.get("class", []))]
    plots = body.select("div.plotly-graph-div")
    captioned = 0
    for fig in body.select("figure"):
        if fig.select_one("figcaption") and (fig.select_one("img") or fig.select_one("svg")):
            captioned += 1
    return {
        "words": prose_words(_prose_text(body, main=False)),
        "main_words": main_words,
        "sentences": sentences,
        "words_per_sentence": round(main_words / sentences, 1) if sentences else None,
        "tables": len(body.select("table")),
        "figures": len(images) + len(plots),
        "captioned": captioned,
        "alt": sum(_meaningful_alt(img) for img in images),
    }


def pages(html: Path) -> list[Path]:
    """The book's pages under ``html``, in file order (search and index pages left out)."""
    found = []
    for path in sorted(html.rglob("*.html")):
        rel = path.relative_to(html)
        if rel.name in SKIPPED or (rel.parts and rel.parts[0] in SKIPPED_DIRS):
            continue
        found.append(path)
    return found


def measure(html: Path) -> dict[str, dict]:
    """Metrics per page (keyed by its path under ``html``, without ``.html``)."""
    return {str(p.relative_to(html).with_suffix("")): page_metrics(p) for p in pages(html)}


COLUMNS = ("words", "main_words", "words_per_sentence", "tables", "figures", "captioned", "alt")


def totals(metrics: dict[str, dict]) -> dict:
    """Sums over pages (words per sentence: over all pages' main prose)."""
    out = {c: sum(m[c] for m in metrics.values()) for c in COLUMNS if c != "words_per_sentence"}
    sentences = sum(m["sentences"] for m in metrics.values())
    out["sentences"] = sentences
    out["words_per_sentence"] = round(out["main_words"] / sentences, 1) if sentences else None
    return out


def table(metrics: dict[str, dict]) -> str:
    """A plain-text table of ``metrics`` with a total row."""
    width = max([len(p) for p in metrics] + [5])
    head = f"{'page':<{width}} " + " ".join(f"{c:>10}" for c in COLUMNS)
    rows = [head, "-" * len(head)]
    book = {p: m for p, m in metrics.items() if not p.startswith("api/")}
    summary = [("TOTAL without api/", totals(book)), ("TOTAL", totals(metrics))]
    for name, m in list(metrics.items()) + summary:
        cells = " ".join(f"{'-' if m[c] is None else m[c]:>10}" for c in COLUMNS)
        rows.append(f"{name:<{width}} {cells}")
    return "\n".join(rows)


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("html", type=Path, help="a built book's HTML folder")
    p.add_argument("--label", required=True, help="names the result: page_metrics-LABEL.json")
    p.add_argument("--commit", default=None, help="the commit the book was built from")
    p.add_argument("--scale", default=None, help="the build's RIA_SCALE, for the record")
    p.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = p.parse_args(argv)
    if not (args.html / "intro.html").is_file() and not list(args.html.glob("*.html")):
        p.error(f"no built pages in {args.html}")
    metrics = measure(args.html)
    print(table(metrics))
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / f"page_metrics-{args.label}.json"
    record = {
        "label": args.label,
        "commit": args.commit or _commit(),
        "scale": args.scale,
        "pages": metrics,
        "total": totals(metrics),
        "total_without_api": totals({p: m for p, m in metrics.items() if not p.startswith("api/")}),
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"written: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
