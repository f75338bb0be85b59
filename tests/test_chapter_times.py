"""The chapter card (ria_core.teaching.chapter_times): its word count, reading time, and the
execution times recorded from a build's jupyter-cache."""

import json
from pathlib import Path

import nbformat
import pytest

from ria_core.teaching import chapter_times as ct

CHAPTER = """# %% [markdown]
# # A title
#
# One two three four, with $x^2 + y$ and `code` and {cite:t}`guo2022`.

# %% tags=["remove-input"]
chapter_card("00_demo")

# %% [markdown]
# Visible words here.
#
# :::{admonition} Costs
# :class: dropdown
# five hidden words are here
# :::
#
# ```python
# not = "prose"
# ```

# %%
x = 1

# %% tags=["remove-cell"]
assert x == 1

# %% tags=["hide-cell"]
y = 2  # collapsed whole: skipped on a first reading

# %% [markdown] tags=["solution"]
# A model answer that the reading time leaves out.

# %% tags=["grader", "remove-cell"]
expected_1 = 1
"""


@pytest.fixture
def chapters(tmp_path):
    (tmp_path / "00_demo.py").write_text(CHAPTER)
    return tmp_path


def test_prose_words_counts_formulas_code_and_roles_once():
    assert ct.prose_words("one two three") == 3
    assert ct.prose_words("k-means, don't, 2,500 and e.g. this") == 6
    assert ct.prose_words("a $\\hat z_t = g(\\tau)$ b") == 3
    assert ct.prose_words("a \\(x + y\\) b $$\\sum_i x_i$$ c") == 5
    assert ct.prose_words("see [the notation page](notation.md) and `cached_run`") == 6
    assert ct.prose_words("<p>two <em>words</em></p>") == 2


def test_markdown_prose_leaves_out_dropdowns_and_code_but_keeps_titles():
    md = ":::{admonition} Title here\n:class: dropdown\nhidden body\n:::\nafter\n```\ncode\n```"
    assert ct.markdown_prose(md).split() == ["Title", "here", "after"]
    assert "hidden body" in ct.markdown_prose(md, collapsed=True)
    assert "code" not in ct.markdown_prose(md, collapsed=True)
    # A box that is not collapsed stays prose.
    assert "body" in ct.markdown_prose(":::{note}\nbody\n:::")


def test_reading_counts_skip_removed_solution_and_grader_cells(chapters):
    counts = ct.reading_counts("00_demo", chapters)
    # "A title" (2) + "One two three four, with x and x and x" (10) + "Visible words here" (3)
    # + the box's title "Costs" (1).
    assert counts == {"words": 16, "collapsed_words": 5, "code_cells": 2}
    assert ct.reading_minutes(counts) == 3  # 16/180 + 2 cells, rounded up
    assert ct.reading_minutes({"words": 0, "code_cells": 0}) == 1
    assert ct.reading_minutes({"words": 1800, "code_cells": 5}) == 15


def test_missing_chapter_names_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="99_none.py"):
        ct.reading_counts("99_none", tmp_path)
    # The card itself does not fail a chapter's first cell.
    text = ct.card_text("99_none", tmp_path, {"chapters": {}})
    assert text.startswith("**Reading time:** not estimated here")


def test_unmeasured_chapter_says_so(chapters, tmp_path):
    times = ct.load_times(tmp_path / "absent.json")
    assert times == {"chapters": {}}
    text = ct.card_text("00_demo", chapters, times)
    assert "not measured yet" in text
    assert "about 3 min (16 words, 2 code cells; 5 more in collapsed boxes)" in text


def test_format_seconds():
    assert ct.format_seconds(44.6) == "45 s"
    assert ct.format_seconds(185) == "3 min 05 s"
    assert ct.format_seconds(3725) == "1 h 02 min"


def test_record_keeps_other_entries_and_the_card_reads_them(chapters, tmp_path):
    path = tmp_path / "times.json"
    ct.record({"00_demo": 185.04}, "empty", commit="abc1234", cpu="CPU X", path=path)
    ct.record({"00_demo": 40.0, "01_other": 9.0}, "filled", commit="def5678", path=path, cpu="Y")
    data = json.loads(path.read_text())
    demo = data["chapters"]["00_demo"]
    assert demo["empty"]["seconds"] == 185.0 and demo["empty"]["commit"] == "abc1234"
    assert demo["empty"]["processor"] == "CPU X" and demo["empty"]["scale"] == "book"
    assert demo["filled"]["seconds"] == 40.0
    assert set(data["chapters"]) == {"00_demo", "01_other"}
    text = ct.card_text("00_demo", chapters, ct.load_times(path))
    assert "3 min 05 s (first run, book scale), 40 s (cached run, book scale)" in text
    with pytest.raises(ValueError, match="run_cache"):
        ct.record({"00_demo": 1.0}, "warm", path=path)


def test_chapter_card_displays_markdown(chapters, monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    assert ct.chapter_card("00_demo", chapters, {"chapters": {}}) is None
    assert len(shown) == 1 and shown[0].data == ct.card_text("00_demo", chapters, {"chapters": {}})


def _cache_with_times(folder: Path, notebooks: Path, seconds: dict[str, float]) -> None:
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    store = get_cache(str(folder))
    for stem, s in seconds.items():
        path = notebooks / f"{stem}.ipynb"
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(f"x = {s}")])
        nbformat.write(nb, path)
        record = store.add_nb_to_project(str(path))
        bundle = CacheBundleIn(nb, record.uri, data={"execution_seconds": s})
        store.cache_notebook_bundle(bundle, check_validity=False, overwrite=True)


def test_cached_seconds_and_the_command_line(tmp_path):
    build = tmp_path / "_build"
    cache = build / ".jupyter_cache"
    _cache_with_times(cache, tmp_path, {"00_demo": 12.5, "01_other": 70.0})
    # From the cache itself, or from a build folder above it.
    assert ct.cached_seconds(cache) == {"00_demo": 12.5, "01_other": 70.0}
    assert ct.cached_seconds(build) == {"00_demo": 12.5, "01_other": 70.0}
    out = tmp_path / "times.json"
    args = ["--record", str(build), "--run-cache", "filled", "--scale", "smoke", "--out", str(out)]
    assert ct.main(args) == 0
    data = json.loads(out.read_text())
    assert data["chapters"]["01_other"]["filled"]["seconds"] == 70.0
    assert data["chapters"]["01_other"]["filled"]["scale"] == "smoke"
    with pytest.raises(FileNotFoundError, match="global.db"):
        ct.cached_seconds(tmp_path / "nowhere")


def test_the_books_times_file_names_real_chapters_and_runs():
    """book/chapter_times.json, when a build has written it: every entry is a chapter of the
    book, measured at book scale, with its commit and processor."""
    data = ct.load_times()
    for stem, runs in data["chapters"].items():
        assert (ct.default_notebooks() / f"{stem}.py").is_file(), stem
        assert set(runs) <= set(ct.RUN_CACHES), stem
        for rec in runs.values():
            assert rec["seconds"] > 0 and rec["scale"] == "book", stem
            assert rec["commit"] and rec["processor"], stem


def test_every_chapter_has_a_reading_time():
    for path in sorted(ct.default_notebooks().glob("[0-9][0-9]_*.py")):
        counts = ct.reading_counts(path.stem)
        assert counts["words"] > 100 and counts["code_cells"] > 0, path.stem


def test_book_chapters_follow_the_toc_and_leave_out_other_pages(tmp_path):
    toc = tmp_path / "_toc.yml"
    toc.write_text(
        "root: intro\nparts:\n  - caption: A\n    chapters:\n      - file: notebooks/02_b\n"
        "      - file: baselines\n      - file: notebooks/01_a\n"
        "  - caption: Research record\n    chapters:\n      - file: notebooks/r1_x\n"
    )
    assert ct.book_chapters(toc) == ["02_b", "01_a"]
    # The book's own table of contents names chapters that exist.
    for stem in ct.book_chapters():
        assert (ct.default_notebooks() / f"{stem}.py").is_file(), stem


def test_times_table_reads_titles_reading_times_and_records(chapters, tmp_path):
    path = tmp_path / "times.json"
    ct.record({"00_demo": 185.0}, "empty", commit="abc", cpu="X", path=path)
    table = ct.times_table(["00_demo"], chapters, ct.load_times(path))
    row = table.loc["00_demo"]
    assert row["chapter"] == "A title" and row["reading (min)"] == 3
    assert row["first run"] == "3 min 05 s (book scale)"
    assert row["cached run"] == "not measured yet"
