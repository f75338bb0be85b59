"""The findings table (ria_core.experiment.findings) against the stored results/ and by hand."""

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from ria_core import paper
from ria_core.experiment.findings import (
    CANNOT_COMPARE,
    COLUMNS,
    MINUS,
    ROWS,
    VERDICTS,
    Finding,
    FindingsEvidence,
    combined_verdict,
    findings_html,
    findings_markdown,
    findings_table,
    findings_verdict_counts,
    interval_text,
    robustness_note,
    signed,
    sweep_minutes,
)
from ria_core.experiment.results import load_results, t_interval

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "results" / "study"
RETURNS = ROOT / "results" / "returns"
BENCH = ROOT / "bench" / "results" / "study_run-pendulum-ria.json"


@pytest.fixture(scope="module")
def table():
    return findings_table(STUDY, RETURNS)


# ------------------------------------------------------------------- against results/
def test_one_row_per_claim_in_order(table):
    assert list(table.index) == [
        "clustering_no_intervention",
        "clustering_cadm",
        "clustering_tmcl",
        "prediction_error",
        "control_pendulum",
        "returns_pendulum",
        "returns_halfcheetah",
    ]
    assert set(COLUMNS) <= set(table.columns)
    assert table["verdict"].isin(VERDICTS).all()


def test_verdicts_of_the_stored_runs(table):
    assert table["verdict"].to_dict() == {
        "clustering_no_intervention": "supported",
        "clustering_cadm": "not shown",
        "clustering_tmcl": "supported",
        "prediction_error": "contradicted",
        "control_pendulum": "supported",
        "returns_pendulum": "not shown",
        "returns_halfcheetah": CANNOT_COMPARE,
    }
    assert findings_verdict_counts(table) == {
        "supported": 3,
        "contradicted": 1,
        "mixed": 0,
        "not shown": 2,
        CANNOT_COMPARE: 1,
    }


def test_decided_counts_and_seeds(table):
    # Clustering: 4 measures per pair, 10 shared seeds; kNN of both splits against
    # no-intervention, all four against TMCL, none against CaDM.
    assert table.loc["clustering_no_intervention", "extra"]["decided"] == [
        "knn_train",
        "knn_test",
    ]
    assert table.loc["clustering_tmcl", "n_decided"] == 4
    assert table.loc["clustering_cadm", "n_decided"] == 0
    study_rows = table[table["family"].str.startswith("study")]
    assert (study_rows["n_seeds"] == 10).all()
    assert (
        table.loc[["clustering_no_intervention", "clustering_cadm"], "n_comparisons"] == 4
    ).all()
    # The error: against CaDM decided (its error lower), against TMCL not.
    assert table.loc["prediction_error", "extra"]["decided"] == ["cadm"]
    # Pendulum returns: five ranked pairs at 5 seeds, none decided.
    pend = table.loc["returns_pendulum"]
    assert (pend["n_comparisons"], pend["n_decided"], pend["n_seeds"]) == (5, 0, 5)


def test_shown_numbers_are_the_reports(table):
    ev = FindingsEvidence(STUDY, RETURNS)
    row = ev.comparison("no_intervention", "knn_test")
    got = table.loc["clustering_no_intervention"]
    assert got["mean_diff"] == pytest.approx(row["mean_diff"])
    assert (got["holm_low"], got["holm_high"]) == pytest.approx(
        (row["ci_low_corrected"], row["ci_high_corrected"])
    )
    # The corrected interval contains the raw 95% one, recomputed here from the differences.
    raw = t_interval(list(row["differences"]), 0.95)
    assert got["holm_low"] <= raw[0] and raw[1] <= got["holm_high"]
    assert "+4.5 points" in got["ours"] and "[+1.6, +7.4]" in got["ours"]


def test_halfcheetah_cannot_compare_from_the_runs(table):
    row = table.loc["returns_halfcheetah"]
    runs = load_results(RETURNS).query("env == 'halfcheetah'")
    means = runs.groupby("method")["test_return"].mean()
    paper_returns = {
        m: paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in means.index
    }
    assert means.max() < min(paper_returns.values())  # the rule behind "cannot compare"
    assert row["extra"]["means"] == pytest.approx(means.to_dict())
    # The numbers the issue quotes, computed: -134 to +118 against 1,721 to 10,859.
    assert round(means.min()) == -134 and round(means.max()) == 118
    assert (round(min(paper_returns.values())), round(max(paper_returns.values()))) == (1721, 10859)
    assert f"{MINUS}134 (RIA) to +118 (CaDM)" in row["why"] and "1,721 to 10,859" in row["why"]
    # RIA - CaDM is decided (CaDM higher), which the row does not read as a contradiction.
    assert row["extra"]["decided"] == ["cadm"] and row["holm_high"] < 0


def test_pendulum_returns_exclude_the_papers_gaps(table):
    row = table.loc["returns_pendulum"]
    ev = FindingsEvidence(STUDY, RETURNS)
    cmp = ev.return_comparisons("pendulum").set_index("baseline")
    p = paper.TEST_RETURNS["pendulum"]
    for baseline, other in (("cadm", "CaDM"), ("pets", "PETS")):
        assert cmp.loc[baseline, "ci_high_corrected"] < p["RIA"] - p[other], baseline
        # The row names the gaps only where the control lets it read the pairs; with the
        # control stored and not holding (2 seeds), it says why it reads none.
        if row["verdict"] == CANNOT_COMPARE:
            assert "known-parameters control does not hold" in row["why"]
        else:
            assert f"{other} ({signed(p['RIA'] - p[other])})" in row["why"]
    # TMCL's gap lies inside its interval, so the why line does not name it.
    assert (
        cmp.loc["tmcl", "ci_low_corrected"]
        <= p["RIA"] - p["TMCL"]
        <= cmp.loc["tmcl", "ci_high_corrected"]
    )
    assert "TMCL (" not in row["why"]
    assert row["extra"]["shown_baseline"] == "tmcl"  # the paper's best baseline run
    assert (row["extra"]["iterations"], row["extra"]["paper_iterations"]) == (5, 20)


def test_robustness_notes_of_the_study():
    ev = FindingsEvidence(STUDY, RETURNS)
    rob = ev.robustness
    assert robustness_note("no_intervention", "knn_test", rob) == "on every reading"
    assert robustness_note("no_intervention", "knn_train", rob) == (
        "fragile: undecided at the final step alone"
    )
    # The refit reading counts for an ARI only.
    assert "K-means" in robustness_note("tmcl", "ari_test", rob)
    assert "K-means" not in robustness_note("cadm", "pred_error_norm_test", rob)
    assert robustness_note("cadm", "no_such_measure", rob) == "robustness not read"


def test_markdown_has_a_row_per_claim(table):
    text = findings_markdown(table)
    lines = text.splitlines()
    assert len(lines) == 2 + len(table)
    assert lines[0].count("|") == len(COLUMNS) + 1
    assert all(f"**{v}**" in text for v in table["verdict"])


def test_html_has_a_row_per_claim_escaped(table):
    text = findings_html(table, caption="Table <1>")
    assert text.count("<tr>") == 1 + len(table) and text.count("<th>") == len(COLUMNS)
    assert "<caption>Table &lt;1&gt;</caption>" in text
    assert all(f"<strong>{v}</strong>" in text for v in table["verdict"])
    assert "RIA&#x27;s contexts" in text  # quotes escaped, not raw


# ------------------------------------------------------------------- by hand
@pytest.mark.parametrize(
    ("verdicts", "expected"),
    [
        (["agrees", "undecided"], "supported"),
        (["contradicts", "undecided"], "contradicted"),
        (["agrees", "contradicts"], "mixed"),
        (["undecided", "undecided"], "not shown"),
        ([], "not shown"),
    ],
)
def test_combined_verdict(verdicts, expected):
    assert combined_verdict(verdicts) == expected


def test_interval_text_units():
    assert interval_text(0.016, 0.074, "knn_test") == "[+1.6, +7.4]"
    assert interval_text(-450.6, -54.1, "test_return") == f"[{MINUS}451, {MINUS}54]"
    assert interval_text(0.0147, 0.5036, "pred_error_norm_test") == "[+0.01, +0.50]"
    assert interval_text(math.nan, 1.0, "test_return") == "n/a"


def test_sweep_minutes(tmp_path):
    bench = tmp_path / "b.json"
    bench.write_text(json.dumps({"seconds": {"total": 300.0}}))
    assert sweep_minutes(6, 2, bench) == pytest.approx(15.0)  # 3 rounds of 5 minutes
    assert sweep_minutes(5, 2, bench) == pytest.approx(15.0)  # the last round has one run
    assert sweep_minutes(1, 4, bench) == pytest.approx(5.0)
    with pytest.raises(ValueError):
        sweep_minutes(0, 2, bench)
    assert sweep_minutes(6, 2, BENCH) > 0  # the stored benchmark reads


def test_one_more_row_builder():
    # The table grows by one builder (the issue-39 control row will be one).
    def control(ev: FindingsEvidence) -> Finding:
        n = int(ev.returns("pendulum")["seed"].nunique())
        return Finding("control", "a control", "-", f"{n} seeds", "not shown", "a test row.")

    table = findings_table(STUDY, RETURNS, rows=[*ROWS, control])
    assert list(table.index)[-1] == "control" and len(table) == len(ROWS) + 1
    assert table.loc["control", "ours"] == "10 seeds"

    def bad(ev: FindingsEvidence) -> Finding:
        return Finding("bad", "c", "p", "o", "maybe", "w")

    with pytest.raises(ValueError, match="unknown verdicts"):
        findings_table(STUDY, RETURNS, rows=[bad])


def test_table_is_a_frame(table):
    assert isinstance(table, pd.DataFrame) and table.index.name == "key"


def test_control_sentences_follow_the_control_row(table):
    import pandas as pd

    from ria_core.experiment.findings import control_sentences

    row = table.loc["control_pendulum"]
    text = control_sentences(row)
    if row["ours"] == "not run":
        assert "has not been run on the pendulum" in text
    fake = pd.Series({"family": "returns, pendulum", "ours": "X", "extra": {"status": "holds"}})
    assert "it holds: X" in control_sentences(fake)
    fake["extra"] = {"status": "not shown"}
    assert "does not hold: X" in control_sentences(fake)
    assert "no order of the context methods is read" in control_sentences(fake)
