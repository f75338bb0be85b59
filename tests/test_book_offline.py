"""The built book loads nothing from outside its own folder (no CDN, no web fonts).

Scans a built HTML folder: every page's ``<script src>``, ``<link href>``, ``<img>`` /
``<iframe>`` / ``<source>`` / ``<embed>`` / ``<object>`` addresses, inline ``<style>`` blocks and
``style=`` attributes, and every CSS file under ``_static`` (``@import`` and ``url(...)``), and
fails naming the page and the address of anything that points to ``http(s)://`` or ``//``.
Links a reader clicks (``<a href>``) are not loads and are not checked.

Which build: ``RIA_BOOK_HTML`` when set, else ``book/_build/smoke/_build/html`` (``make
book-smoke``, whose ``--path-output book/_build/smoke`` gets a ``_build/html`` of its own), else
``book/_build/html`` (``make book``). ``make test`` runs this file after ``book-smoke``
(target ``book-offline``); without a build the scan is skipped and says why.
"""

from __future__ import annotations

import os
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CANDIDATES = (ROOT / "book/_build/smoke/_build/html", ROOT / "book/_build/html")
EXTERNAL = re.compile(r"^\s*(?:https?:)?//", re.IGNORECASE)
CSS_URL = re.compile(r"""url\(\s*(['"]?)([^'")]+)\1\s*\)|@import\s+(['"])([^'"]+)\3""", re.I)

# Tag -> attributes whose address the browser loads while showing the page.
LOADING_ATTRS: dict[str, tuple[str, ...]] = {
    "script": ("src",),
    "link": ("href",),
    "img": ("src", "srcset"),
    "iframe": ("src",),
    "source": ("src", "srcset"),
    "embed": ("src",),
    "object": ("data",),
    "video": ("src", "poster"),
    "audio": ("src",),
    "image": ("href", "xlink:href"),  # SVG
    "use": ("href", "xlink:href"),  # SVG
}


def css_references(text: str) -> list[str]:
    """Addresses named by ``url(...)`` and ``@import`` in CSS text."""
    return [m.group(2) or m.group(4) for m in CSS_URL.finditer(text)]


def _addresses(attr: str, value: str) -> list[str]:
    if attr == "srcset":
        return [part.strip().split(" ")[0] for part in value.split(",") if part.strip()]
    return [value]


class _PageScanner(HTMLParser):
    """Collects every external address a page would load."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.found: list[tuple[str, str]] = []  # (what, address)
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        tag = tag.lower()
        names = LOADING_ATTRS.get(tag, ())
        for attr, value in attrs:
            if value is None:
                continue
            attr = attr.lower()
            if attr in names:
                self.found += [(f"<{tag} {attr}>", a) for a in _addresses(attr, value)]
            elif attr == "style":
                self.found += [("style= attribute", a) for a in css_references(value)]
        if tag == "style":
            self._in_style = True

    def handle_endtag(self, tag: str) -> None:
        if tag.lower() == "style":
            self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.found += [("<style> block", a) for a in css_references(data)]


def external_references(html_dir: Path) -> tuple[int, list[str]]:
    """Scan a built HTML folder: (pages scanned, ``"page: what address"`` for each offender)."""
    problems: list[str] = []
    pages = sorted(html_dir.rglob("*.html"))
    for page in pages:
        scanner = _PageScanner()
        scanner.feed(page.read_text(encoding="utf-8", errors="replace"))
        rel = page.relative_to(html_dir)
        problems += [f"{rel}: {what} {url}" for what, url in scanner.found if EXTERNAL.match(url)]
    static = html_dir / "_static"
    for css in sorted(static.rglob("*.css")) if static.is_dir() else []:
        rel = css.relative_to(html_dir)
        text = css.read_text(encoding="utf-8", errors="replace")
        problems += [f"{rel}: CSS {a}" for a in css_references(text) if EXTERNAL.match(a)]
    return len(pages), problems


def built_book() -> Path | None:
    """The HTML folder to scan, or None when there is no build."""
    env = os.environ.get("RIA_BOOK_HTML")
    if env:
        return Path(env)
    for path in CANDIDATES:
        if (path / "index.html").is_file():
            return path
    return None


def test_scanner_finds_every_kind_of_external_load(tmp_path: Path) -> None:
    (tmp_path / "_static").mkdir()
    (tmp_path / "page.html").write_text(
        "<html><head>"
        '<script src="https://cdn.example.org/mathjax.js"></script>'
        '<script src="_static/local.js"></script>'
        '<link rel="stylesheet" href="//fonts.example.org/css">'
        '<link rel="stylesheet" href="_static/local.css">'
        "<style>@import 'http://example.org/a.css'; .x { background: url(img.png) }</style>"
        '</head><body><a href="https://example.org/paper">a link is not a load</a>'
        '<img src="http://example.org/x.png"><div style="background: url(\'//e.org/b.png\')">'
        "</div></body></html>"
    )
    (tmp_path / "_static" / "theme.css").write_text(
        "@import url('https://fonts.example.org/font.css');\n"
        "@font-face { src: url(fonts/local.woff2) format('woff2'); }\n"
        '.y { background: url("http://example.org/bg.png") }\n'
    )
    pages, problems = external_references(tmp_path)
    assert pages == 1
    text = "\n".join(problems)
    for url in (
        "https://cdn.example.org/mathjax.js",
        "//fonts.example.org/css",
        "http://example.org/a.css",
        "http://example.org/x.png",
        "//e.org/b.png",
        "https://fonts.example.org/font.css",
        "http://example.org/bg.png",
    ):
        assert url in text, f"{url} not reported"
    assert "example.org/paper" not in text
    assert "local" not in text
    assert len(problems) == 7


def test_built_book_loads_nothing_from_outside() -> None:
    html_dir = built_book()
    if html_dir is None:
        pytest.skip(
            "no built book to scan: run `make book-smoke` (book/_build/smoke/_build/html) or "
            "`make book`, or set RIA_BOOK_HTML to a built HTML folder"
        )
    assert (html_dir / "index.html").is_file(), f"{html_dir} holds no built book (no index.html)"
    pages, problems = external_references(html_dir)
    assert pages > 0
    assert not problems, (
        f"{len(problems)} reference(s) to outside the book in {html_dir} ({pages} pages):\n"
        + "\n".join(problems)
    )
    mathjax = html_dir / "_static" / "mathjax" / "tex-chtml.js"
    assert mathjax.is_file(), "MathJax is not served from the book (_static/mathjax/tex-chtml.js)"


# --- chapter 7's interactive figure (plotly, ria_core.analysis.interactive) ----------------------

CHAPTER_7 = Path("notebooks") / "07_cluster_analysis.html"


def _plotly_page(tmp_path: Path, include_plotlyjs: bool | str) -> Path:
    """A page holding one context explorer, as a notebook cell's HTML output would."""
    import numpy as np
    import plotly.graph_objects as go

    from ria_core.analysis.interactive import figure_html

    fig = go.Figure(go.Scatter(x=np.arange(3), y=np.arange(3), mode="markers"))
    html = fig.to_html(full_html=False, include_plotlyjs=include_plotlyjs)
    if include_plotlyjs is True:
        html = figure_html(fig)
    (tmp_path / "_static").mkdir(exist_ok=True)
    page = tmp_path / "page.html"
    page.write_text(f"<html><body><div class='cell_output'>{html}</div></body></html>")
    return page


def test_inline_plotly_figure_loads_nothing_but_a_cdn_one_is_caught(tmp_path: Path) -> None:
    _plotly_page(tmp_path, True)
    pages, problems = external_references(tmp_path)
    assert pages == 1 and problems == []
    assert "Plotly.newPlot" in (tmp_path / "page.html").read_text()
    # The same figure with plotly.js from its CDN is what the scan exists to catch.
    _plotly_page(tmp_path, "cdn")
    _, problems = external_references(tmp_path)
    assert len(problems) == 1 and "cdn.plot.ly" in problems[0], problems


def test_built_chapter_7_carries_its_interactive_figure_inline() -> None:
    html_dir = built_book()
    if html_dir is None or not (html_dir / CHAPTER_7).is_file():
        pytest.skip(f"no built book with {CHAPTER_7} to check (see the module docstring)")
    text = (html_dir / CHAPTER_7).read_text(encoding="utf-8", errors="replace")
    assert text.count("Plotly.newPlot") == 1, "chapter 7 should show one interactive figure"
    # plotly.js itself is in the page (its bundle announces its version), loaded from nowhere.
    assert re.search(r"plotly\.js v\d+\.\d+\.\d+", text), "plotly.js is not embedded in the page"
    # (The bundle names cdn.plot.ly as a base address for map data, which a scatter never loads.)
    assert 'src="https://cdn.plot.ly' not in text
