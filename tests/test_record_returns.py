"""The research record's MuJoCo and returns machinery against the stored results.

ria_core/experiment/record_mujoco.py, record_returns.py and record_hc_returns.py: by hand on
small tables where the logic is the point, and on results/ where a function reads stored runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ria_core import paper
from ria_core.experiment import record_hc_returns, record_mujoco, record_returns
from ria_core.experiment.record_earlier import load_earlier
from ria_core.experiment.report import MEASURED, paired_comparisons, return_comparisons
from ria_core.experiment.results import load_results

RESULTS = Path(__file__).resolve().parents[1] / "results"
STUDY, T2, RETURNS = RESULTS / "study", RESULTS / "study_t2", RESULTS / "returns"


@pytest.fixture(scope="module")
def readings():
    return {
        env: record_mujoco.family_reading(STUDY, T2, env)
        for env in ("halfcheetah", "cripple_halfcheetah")
    }


@pytest.fixture(scope="module")
def returns_runs():
    runs = load_results(RETURNS)
    # As R6 reads them: the known-parameters control's runs are read in a section of their own.
    runs = runs[runs["method"] != "known_params"]
    return runs[runs["env"] == "pendulum"], runs[runs["env"] == "halfcheetah"]


# record_mujoco


def test_family_reading_holds_the_ranked_pairs_drift_and_ablation(readings):
    for env, r in readings.items():
        assert set(r.answer["baseline"]) == {"no_intervention", "cadm", "tmcl"}, env
        assert len(r.answer) == 15 and len(r.ablations) == len(MEASURED)
        assert r.n_reruns == 6 and r.drift is not None
        assert record_mujoco.drift_line(r).startswith(f"{env}, 6 reruns on two threads")


def test_context_facts_and_text():
    facts = record_mujoco.context_facts(STUDY)
    assert set(facts["knn"].index.get_level_values("env")) == {"halfcheetah", "cripple_halfcheetah"}
    assert facts["hc_masses"] == {0.2, 0.3, 0.4, 0.5, 1.5, 1.6, 1.7, 1.8}
    assert (facts["cr_rest"]["knn_train"] >= record_mujoco.CEILING).all()
    view = record_mujoco.knn_view(facts)
    assert {"chance train", "chance test"} <= set(view.columns)
    text = record_mujoco.context_text(facts, 0.7)
    assert text.count("\n- ") == 2 and "0.700 or more" in text


def test_earlier_lines_and_changes(readings):
    study, _ = load_earlier(RESULTS)
    envs = ["cripple_halfcheetah", "halfcheetah"]
    lines = record_mujoco.test_transition_lines(study, envs)
    assert len(lines) == 2 and all("test / train error at least" in line for line in lines)
    assert record_mujoco.earlier_ari_lines(study, envs)[-1].startswith("pendulum, ria")
    old = {env: paired_comparisons(study, env, correction="none") for env in envs}
    assert "ria vs no_intervention on these families" in record_mujoco.central_line(old)
    answers = {env: r.answer for env, r in readings.items()}
    changes = record_mujoco.mujoco_changes(old, answers)
    assert len(changes) == 2 * 3 * 3  # families x ranked pairs x shared measures
    both, changed, changed_raw = record_mujoco.changed_rows(changes)
    assert len(changed) <= len(both) and len(changed_raw) <= len(both)
    assert record_mujoco.changes_line(changes, answers).startswith(f"{len(changed)} of the")
    pooled = record_mujoco.pooled_reading(STUDY)
    assert len(pooled) == 1 and pooled.iloc[0]["metric"] == "ari_both"
    old_row = (
        old["halfcheetah"].set_index(["baseline", "metric"]).loc[("no_intervention", "ari_both")]
    )
    assert "Read the same raw way" in record_mujoco.changes_text(changes, old_row, pooled.iloc[0])
    seeds = {env: {"ria": 5} for env in envs}
    text = record_mujoco.summary_text(readings, seeds, 21, changes, "undecided")
    assert "holds 5 (on cripple_halfcheetah) and 5 (on halfcheetah) of its 21" in text
    assert "is undecided in the re-run" in text


# record_returns: by hand


def test_return_words_and_intervals():
    row = pd.Series({"verdict": "contradicts", "n_seeds": 3, "baseline": "cadm"})
    assert record_returns.verdict_words(row) == "cadm earns more, against the paper"
    assert record_returns.return_word(row) == "contradicts"
    one = row.copy()
    one["n_seeds"] = 1
    assert record_returns.return_word(one) == "one seed"
    assert record_returns.interval_texts([np.nan, -1.4], [np.nan, 2.6]) == ["n/a", "[-1, +3]"]


def test_decided_sentence_names_each_kind():
    undecided = pd.DataFrame({"ci_low_corrected": [-10.0], "ci_high_corrected": [10.0]})
    reading = {
        "agrees": ["cadm"],
        "contradicts": [],
        "undecided": undecided,
        "ranked": [0, 1],
        "complete": True,
        "far_wider": True,
    }
    assert record_returns.decided_sentence(reading) == (
        "**1 of the 2 ranked pairs are decided**: RIA earns more than `cadm`, as the paper says; "
        "the other 1 are not shown: every undecided pair's corrected interval is far wider "
        "than its mean difference."
    )
    reading |= {"agrees": [], "undecided": undecided.iloc[:0], "complete": False}
    assert record_returns.decided_sentence(reading) == "**No ranked pair is decided yet**."


def test_group_helpers():
    names = {"g0": "light", "g1": "heavy"}
    assert record_returns.group_list([], names) == "no group"
    assert record_returns.group_list(["g0", "g1"], names) == "the groups *light*; *heavy*"
    frame = pd.DataFrame(
        {"g0_error": [1, 2, 3, 4], "g0_return": [4, 3, 2, 1], "g1_error": [1, 2, 3, 4]}
    ).assign(g1_return=[1, 2, 3, 4])
    rho = record_returns.group_rho(frame, names)
    assert rho.loc["light", "rho"] == pytest.approx(-1) and rho.loc[
        "heavy", "rho"
    ] == pytest.approx(1)
    assert list(record_returns.linked(rho).index) == ["light"]


# record_returns on the stored runs


def test_pendulum_reading(returns_runs):
    runs, _ = returns_runs
    cmp = return_comparisons(runs, "pendulum")
    assert record_returns.comparison_view(cmp).shape == (len(cmp), 5)
    assert record_returns.comparison_lines(cmp).count("\n") == len(cmp) - 1
    assert record_returns.missing_pairs(runs) == []
    reading = record_returns.ranked_reading(cmp, runs)
    assert reading["complete"] and len(reading["ranked"]) == 5
    assert reading["paper_gap"] == pytest.approx(
        paper.TEST_RETURNS["pendulum"]["RIA"] - paper.TEST_RETURNS["pendulum"]["PETS"]
    )
    assert record_returns.pets_text(reading).startswith("**RIA against PETS (5 shared seeds):**")
    gaps = record_returns.paper_gap_table(reading["ranked"])
    assert set(gaps.index) == {"ria − cadm", "ria − tmcl", "ria − pets"}  # the paper gives these
    assert record_returns.paper_gap("no_intervention") is None
    order = record_returns.return_order(runs)
    assert order.is_monotonic_decreasing
    assert "`ria`'s mean return ranks" in record_returns.gaps_text(gaps, order, reading["ranked"])
    assert record_returns.family_line(reading["ranked"]).startswith(
        "ranked pairs in the Holm family: 5 of 5"
    )
    rho, p = record_returns.error_return_correlation(runs)
    pandas_rho = runs[["pred_normalised_test_mean", "test_return"]].corr(method="spearman")
    assert rho == pytest.approx(pandas_rho.iloc[0, 1]) and 0 <= p <= 1
    assert f"{rho:+.2f}" in record_returns.error_return_text(len(runs), rho, p)


def test_one_model_planned_twice():
    same, twice = record_returns.episode_twice(RESULTS / "returns_pilot", RETURNS)
    assert same and len(twice) == 4
    assert np.allclose(twice["difference"], twice["pilot's episode"] - twice["this run's episode"])
    assert record_returns.episode_sd(twice) > 0


# record_hc_returns


def test_halfcheetah_reading(returns_runs):
    runs, hc = returns_runs
    seeds = hc.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int))).to_dict()
    owed = record_hc_returns.hc_owed(seeds)
    assert len(owed) == sum(record_hc_returns.HC_PLANNED.values()) - len(hc)
    assert record_hc_returns.hc_owed({}) == [
        f"{m} seed {s}" for m in ("ria", "cadm", "pets") for s in range(3)
    ]
    assert record_hc_returns.hc_paper_order() == ["ria", "cadm", "pets"]
    models = record_hc_returns.hc_models(hc)
    assert list(models.index) == list(record_returns.return_order(hc).index)
    cmp = return_comparisons(hc, "halfcheetah")
    text = record_hc_returns.hc_order_text(hc, cmp)
    assert "the paper's: `ria` > `cadm` > `pets`" in text
    decided = cmp[cmp["paper_ranks"] & (cmp["n_seeds"] > 1) & (cmp["verdict"] != "undecided")]
    for baseline, diffs in record_hc_returns.hc_thin(hc, decided).items():
        assert len(diffs) == 2, baseline
    pend_cmp = return_comparisons(runs, "pendulum")
    gaps = record_returns.paper_gap_table(record_returns.ranked_reading(pend_cmp, runs)["ranked"])
    summary = record_hc_returns.summary_text(runs, pend_cmp, gaps, hc, cmp)
    assert summary.startswith("All the pendulum runs: ")
    assert f"{len(hc)} of the 9 planned runs are stored" in summary
