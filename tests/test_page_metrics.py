"""bench/page_metrics.py: prose, tables and figures of a built page, on a small page shaped
like Jupyter Book's."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("page_metrics", ROOT / "bench" / "page_metrics.py")
page_metrics = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(page_metrics)

PAGE = """<html><body>
<nav class="bd-sidebar">Navigation words that do not count</nav>
<article class="bd-article">
<h1>A title<a class="headerlink" href="#">#</a></h1>
<p>One two three <span class="math notranslate nohighlight">\\(x^2 + y\\)</span> four.</p>
<div class="cell tag_hide-input"><div class="cell_input"><pre>code = "not prose"</pre></div>
<div class="cell_output"><div class="output stream"><pre>printed output</pre></div>
<p>Displayed markdown counts.</p>
<table><tr><td>table words</td></tr></table></div></div>
<div class="admonition dropdown"><p class="admonition-title">Box title</p>
<p>Five words hidden in box.</p></div>
<figure id="fig-a"><img alt="A described plot" src="_images/a.png"/>
<figcaption><p>Caption here.</p></figcaption></figure>
<img alt="b.png" src="_images/b.png"/>
<div class="plotly-graph-div"></div>
</article></body></html>"""


def test_one_page(tmp_path):
    path = tmp_path / "page.html"
    path.write_text(PAGE)
    m = page_metrics.page_metrics(path)
    # A title (2), One two three x four (5), Displayed markdown counts (3), Box title (2),
    # Caption here (2) = 14; the box's body adds 5.
    assert m["main_words"] == 14
    assert m["words"] == 19
    assert m["tables"] == 1
    assert m["figures"] == 3  # two images and an interactive plot
    assert m["captioned"] == 1
    assert m["alt"] == 1  # "b.png" is the file's name, not an alt text


def test_the_command_writes_its_json(tmp_path, capsys):
    html = tmp_path / "html"
    (html / "notebooks").mkdir(parents=True)
    (html / "intro.html").write_text(PAGE)
    (html / "notebooks" / "ch.html").write_text(PAGE)
    (html / "search.html").write_text(PAGE)
    out = tmp_path / "results"
    assert page_metrics.main([str(html), "--label", "t", "--commit", "abc", "--out", str(out)]) == 0
    data = json.loads((out / "page_metrics-t.json").read_text())
    assert set(data["pages"]) == {"intro", "notebooks/ch"}
    assert data["total"]["tables"] == 2 and data["commit"] == "abc"
    assert "TOTAL" in capsys.readouterr().out
