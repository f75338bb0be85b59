"""The introduction page: its three lines of findings against the stored results, its path
table against the chapters' cards, and its pipeline figure."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ria_core.teaching import book_path

ROOT = Path(__file__).resolve().parents[1]
INTRO = ROOT / "book" / "intro.md"


@pytest.fixture(scope="module")
def findings():
    from ria_core.experiment.findings import findings_table

    return findings_table(ROOT / "results" / "study", ROOT / "results" / "returns")


def _finding_lines() -> dict[str, str]:
    """The numbered lines of the section 'The findings in three lines', by their bold word."""
    section = INTRO.read_text().split("## The findings in three lines", 1)[1].split("\n## ", 1)[0]
    listing = section.strip().split("\n\n")[0]  # the numbered list: one block, no blank line
    items = re.split(r"\n\d\. ", "\n" + listing)
    lines = {}
    for item in items:
        m = re.match(r"\*\*(\w+):\*\*", item.strip())
        if m:
            lines[m.group(1)] = " ".join(item.split())
    return lines


def test_the_introduction_has_three_lines_of_findings_and_no_numbers():
    lines = _finding_lines()
    assert list(lines) == ["Clustering", "Prediction", "Returns"]
    # Plain Markdown cannot compute a number, so the lines state none.
    assert not any(re.search(r"\d", text) for text in lines.values()), lines


def test_the_clustering_line_matches_the_findings_table(findings):
    line = _finding_lines()["Clustering"]
    verdict = findings["verdict"]
    # "better than RIA without the intervention and TMCL, as the paper claims"
    assert verdict["clustering_no_intervention"] == "supported"
    assert verdict["clustering_tmcl"] == "supported"
    assert "without the intervention and of TMCL, as the paper claims" in line
    # "against CaDM no lead is shown"
    assert verdict["clustering_cadm"] == "not shown"
    assert "against CaDM no lead is shown" in line
    # "name their setting": the measure decided against no-intervention is the kNN accuracy
    # (the setting a context's neighbours name), on the unseen settings among others.
    assert "knn_test" in findings.loc["clustering_no_intervention", "extra"]["decided"]


def test_the_prediction_line_matches_the_findings_table(findings):
    line = _finding_lines()["Prediction"]
    row = findings.loc["prediction_error"]
    # "CaDM predicts better than RIA, the reverse of the paper's ranking; against TMCL nothing"
    assert row["verdict"] == "contradicted"
    assert row["extra"]["decided"] == ["cadm"]
    assert row["holm_low"] > 0  # RIA's error minus CaDM's: above 0, so CaDM's is lower
    assert "CaDM predicts better than RIA, the reverse" in line
    assert "against TMCL nothing is shown" in line


def test_the_returns_line_matches_the_findings_table(findings):
    line = _finding_lines()["Returns"]
    # "no ranking ... can be read yet: the control ... has not yet shown that any context helps"
    assert findings.loc["control_pendulum", "verdict"] == "supported"
    assert findings.loc["returns_pendulum", "verdict"] == "not shown"
    assert findings.loc["returns_pendulum", "n_decided"] == 0
    assert "the true parameters beat no context" in line
    assert "no ranking of the learned contexts' returns is shown" in line
    cheetah = findings.loc["returns_halfcheetah"]
    assert cheetah["verdict"] == "cannot compare"
    # "no method learns to run in our budget": every mean return is below the lowest of the
    # paper's, after fewer iterations than the paper's.
    extra = cheetah["extra"]
    assert max(extra["means"].values()) < min(extra["paper_returns"].values())
    assert extra["iterations"] < extra["paper_iterations"]
    assert "no method learns to run in our budget" in line


def test_the_introduction_links_the_findings_table_that_chapter_8_labels():
    assert "<findings-table>`" in INTRO.read_text()
    assert "(findings-table)=" in (ROOT / "notebooks" / "08_findings.py").read_text()


def test_the_path_table_is_what_the_chapter_cards_say_now():
    """Rerun `python -m ria_core.teaching.book_path book/intro.md` when this fails."""
    assert book_path.current_block(INTRO) == book_path.path_markdown()


def test_the_path_follows_the_table_of_contents():
    toc = (ROOT / "book" / "_toc.yml").read_text()
    files = re.findall(r"file: (\S+)", toc)
    positions = [files.index(doc) for doc in book_path.MAIN_PATH if doc != "intro"]
    assert positions == sorted(positions)
    assert re.search(r"^root: intro$", toc, re.M)


def test_the_pipeline_figure_is_numbered_captioned_and_described():
    text = INTRO.read_text()
    block = text.split("```{figure} _static/pipeline.svg", 1)[1].split("```", 1)[0]
    assert ":name: fig-pipeline" in block and ":alt: " in block
    caption = block.split("\n\n", 1)[1].strip()
    assert caption.startswith("RIA's pipeline.")
    assert (ROOT / "book" / "_static" / "pipeline.svg").is_file()
