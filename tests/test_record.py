"""The research record's machinery (ria_core/experiment/record_*.py) against the stored results.

The record pages (notebooks/r*_*.py) assert what each sentence says; these tests check the
library functions behind them: by hand on small tables where the logic is the point, and on
results/ where a function reads stored runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ria_core.experiment import (
    record_ablations,
    record_design,
    record_earlier,
    record_rerun,
    record_text,
)
from ria_core.experiment.report import MEASURED, MEASURED_NAMES
from ria_core.method.methods import METHODS

RESULTS = Path(__file__).resolve().parents[1] / "results"
STUDY, M1, T2 = RESULTS / "study", RESULTS / "study_m1", RESULTS / "study_t2"


@pytest.fixture(scope="module")
def rerun():
    return record_rerun.load_rerun(STUDY)


@pytest.fixture(scope="module")
def earlier():
    return record_earlier.load_earlier(RESULTS)


def _row(method, baseline, metric, verdict, raw=None, n=5, ranks=True):
    return {
        "method": method,
        "baseline": baseline,
        "metric": metric,
        "verdict": verdict,
        "verdict_raw": raw or verdict,
        "n_seeds": n,
        "paper_ranks": ranks,
    }


# record_text: by hand


def test_name_list_joins_with_commas_and_and():
    assert record_text.name_list([]) == ""
    assert record_text.name_list(["a"]) == "`a`"
    assert record_text.name_list(["a", "b", "c"]) == "`a`, `b` and `c`"


def test_answer_sentences_count_each_verdict_and_the_raw_differences():
    table = pd.DataFrame(
        [
            _row("ria", "cadm", "knn_train", "agrees"),
            _row("ria", "cadm", "knn_test", "agrees"),
            _row("ria", "tmcl", "knn_train", "undecided", raw="agrees"),
        ]
    )
    text = record_text.answer_sentences(table, MEASURED_NAMES)
    assert "in 2 of the 3 comparisons: `ria` vs `cadm` on all 2 measures" in text
    assert "in none of the 3 comparisons" in text  # nothing contradicts
    assert "1 of the 3 verdicts differs" in text and "*agrees* for `ria` vs `tmcl`" in text


def test_verdict_and_ablation_sentences_name_each_side():
    table = pd.DataFrame(
        [
            _row("ria", "cadm", "ari_train", "agrees", n=1),
            _row("ria", "cadm", "ari_test", "undecided", n=1),
        ]
    )
    text = record_text.verdict_sentences(table, record_earlier.METRIC_NAMES)
    assert text == (
        "- `ria` vs `cadm` (1 seed): *agrees* on ARI on the training settings; *undecided* on "
        "ARI on the test settings."
    )
    abl = pd.DataFrame(
        [
            _row("a", "b", "knn_train", "first better", ranks=False),
            _row("a", "b", "knn_test", "second better", ranks=False),
        ]
    )
    assert "`a` better on *kNN accuracy, training settings*; `b` better" in (
        record_text.ablation_sentences(abl, MEASURED_NAMES)
    )


def test_where_it_changes_skips_refit_for_measures_without_kmeans():
    row = pd.Series(
        {"metric": "knn_train", "estimate": "agrees", "final": "undecided", "refit": "undecided"}
    )
    assert record_text.where_it_changes(row) == "undecided under the final step alone"
    row["metric"] = "ari_train"
    assert record_text.where_it_changes(row) == (
        "undecided under the final step alone and the final step with K-means refitted"
    )


def test_robustness_sentence_with_nothing_decided():
    table = pd.DataFrame(
        [{"method": "ria", "baseline": "cadm", "metric": "knn_train", "estimate": "undecided"}]
    ).assign(fragile=False, final="undecided")
    assert "no verdict is decided, and none would be" in record_text.robustness_sentence(table)


def test_comparison_row_wants_exactly_one_row(rerun):
    row = record_text.comparison_row("ria", "cadm", "knn_train", rerun.answer)
    assert row["n_seeds"] == 10
    with pytest.raises(KeyError):
        record_text.comparison_row("ria", "pets", "knn_train", rerun.answer)


# record_text and record_rerun on the stored re-run


def test_the_rerun_loads_the_fifteen_comparisons_and_the_views(rerun):
    assert len(rerun.runs) == 70 and len(rerun.answer) == 15
    assert record_text.narrow(rerun.answer).shape == (15, 4)
    view = record_text.corrected_view(rerun.answer, MEASURED_NAMES)
    assert list(view.columns) == ["seeds", "mean", "Holm interval", "verdict"]
    assert len(record_text.cells(rerun.answer, "verdict", "agrees")) == 6
    assert set(record_text.verdicts_of(rerun.answer, "ria", "tmcl").index) == set(MEASURED)


def test_robustness_sentence_and_fragile_list_on_the_stored_table(rerun):
    text = record_text.robustness_sentence(rerun.robust, section="below")
    assert text.startswith(
        "Of the 7 decided verdicts, **3 hold under every other reading** (below)"
    )
    assert "The other 4 are **fragile**" in text
    readings = ["estimate", *(c for c in record_text.READINGS if c in rerun.robust)]
    assert record_text.fragile_list(rerun.robust, readings, MEASURED_NAMES).startswith(
        "4 of the 15 verdicts change"
    )


def test_pendulum_runs_text_counts_methods_and_runs(rerun):
    text = record_rerun.pendulum_runs_text(rerun.runs)
    assert text.startswith("The re-run's pendulum runs: 10 methods, 70 runs.")
    assert "have 10 seeds each" in text and "have 5 each" in text
    seeds = record_rerun.seeds_per_method(rerun.runs)
    assert list(seeds) == [m for m in METHODS if m in seeds]


def test_holdings_text_says_complete_or_what_is_stored():
    complete = {env: dict(record_rerun.MUJOCO_PLAN) for env in record_rerun.MUJOCO_FAMILIES}
    assert "all of them are stored" in record_rerun.holdings_text(complete, "M", "E")
    partial = {"halfcheetah": {"ria": 1}, "cripple_halfcheetah": {}}
    text = record_rerun.holdings_text(partial, "M", "E")
    assert "stored so far: halfcheetah: `ria` 1, `no_intervention` 0" in text and "E is" in text
    assert record_rerun.mujoco_seeds(STUDY) == complete


def test_in_short_reads_the_knn_lead_in_points(rerun):
    lead = rerun.answer.set_index(["baseline", "metric"])["mean_diff"]
    text = record_rerun.in_short(rerun.answer, rerun.runs)
    assert f"by {100 * lead['no_intervention', 'knn_train']:.1f} points" in text


def test_tables_beside_the_verdicts(rerun):
    beside = record_rerun.beside_table(rerun.runs)
    assert list(beside.index) == [m for m in METHODS if m in set(rerun.runs["method"])]
    counts = record_rerun.converged_counts(rerun.estimates)
    assert set(counts) == set(MEASURED) and all(0 <= n <= 70 for n in counts.values())
    per_setting = record_rerun.setting_errors_table(STUDY)
    assert per_setting.shape[0] == 16 and per_setting.index[0].startswith("mass ")
    gap = record_rerun.cadm_gap(per_setting)
    assert len(gap["extreme"]) == 2 and 0 < gap["extreme_share"] <= 1


def test_drift_and_rerun_pairs(rerun):
    from ria_core.experiment.robustness import rerun_drift

    drift = rerun_drift(STUDY, T2).query("env == 'pendulum'")
    table = record_rerun.drift_against_spread(drift, rerun.estimates)
    assert list(table.index) == [MEASURED_NAMES[m] for m in MEASURED]
    assert np.allclose(table["median / std"], table["median |drift|"] / table["seed-to-seed std"])
    pairs = record_rerun.rerun_pairs(T2, STUDY, rerun.runs)
    assert len(pairs) == 6 and set(pairs["threads_rerun"]) == {2} and set(pairs["threads"]) == {1}


def test_setting_sets_rescore_the_stored_final_step_ari(rerun):
    scores = record_rerun.setting_set_scores(STUDY, [0])
    assert list(scores["settings"]) == list(record_rerun.SETTING_SETS)
    stored = rerun.runs.query("method == 'ria' and seed == 0")["cluster_train_ari"].iloc[0]
    assert scores["ari"].iloc[0] == pytest.approx(stored, abs=1e-12)
    assert list(scores["n"]) == [9, 3, 3, 4, 3, 2]
    assert record_rerun.setting_set_table(scores).shape == (6, 4)
    curve = record_rerun.mean_curve(STUDY, "ria")
    assert curve.index.max() == 3000.0


# record_design


def test_design_helpers():
    assert all(round(v, 3) == 0.714 for v in record_design.merge_split_ari().values())
    knobs = record_design.measurement_knobs()
    assert knobs["measurement"] == "balanced" and knobs["K-means restarts"] == 50
    assert len(record_design.holm_family()) == 15
    calibration = record_design.interval_calibration(seeds=(3,), trials=200)
    assert list(calibration.columns) == ["Student t", "percentile bootstrap"]
    assert list(record_design.method_switches().index) == list(METHODS)
    assert record_design.method_descriptions().count("\n- ") == len(METHODS) - 1


def test_provenance_lines_name_every_folder():
    text = "\n".join(record_design.provenance_lines(RESULTS))
    for folder in ("results/study,", "results/study_m1", "results/study_t2", "earlier/study_m1"):
        assert folder in text, folder
    assert "clean tree: True" in text and "code versions" in text


# record_earlier


def test_earlier_answer_and_changes(earlier, rerun):
    study, study_m1 = earlier
    assert not study_m1.empty
    raw, corrected, answer = record_earlier.earlier_answer(study)
    assert len(answer) == 15 and (corrected["verdict_raw"] == raw["verdict"]).all()
    changes = record_earlier.verdict_changes(answer, rerun.answer, {"cadm", "tmcl"})
    assert changes.shape == (6, 2)
    assert set(changes.index.get_level_values("measure")) == set(
        record_earlier.SHARED_NAMES.values()
    )
    means = record_earlier.curve_means(RESULTS / "earlier" / "study")
    assert {"ria", "cadm", "tmcl"} <= set(means.columns)
    levels = record_earlier.ari_levels(study, rerun.estimates)
    text = record_earlier.levels_text(levels)
    assert f"{levels['train_old']:.2f}" in text and f"{levels['test_new']:.2f}" in text


# record_ablations


def test_ablations_of_both_studies(earlier):
    table, runs, estimates = record_ablations.rerun_ablations(STUDY, M1)
    assert len(table) == 40 and {"ria_m1", "no_intervention_m1"} <= set(runs["method"])
    assert set(estimates["method"]) == set(runs["method"])
    old = record_ablations.earlier_ablations(*earlier)
    changes = record_ablations.ablation_changes(old, table)
    assert changes.shape == (21, 3)  # 7 shared pairs x 3 measures
    frame = pd.DataFrame({"method": ["ria"]})
    assert record_ablations.with_m1(frame, pd.DataFrame()) is frame
    assert list(record_ablations.with_m1(frame, frame)["method"]) == ["ria", "ria_m1"]


def test_context_panels_give_each_runs_stored_ari():
    import matplotlib.pyplot as plt

    fig, aris = record_ablations.plot_context_panels(STUDY, M1, seed=0)
    plt.close(fig)
    assert set(aris) == {(m, s) for m in ("ria", "no_intervention") for s in ("M = 5", "M = 1")}
    from ria_core.experiment.results import load_results

    runs = load_results(STUDY).query("env == 'pendulum' and method == 'ria' and seed == 0")
    assert aris[("ria", "M = 5")] == pytest.approx(runs["cluster_train_ari"].iloc[0])
