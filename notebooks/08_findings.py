# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,mystnb,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Results: what the runs show
#
# The paper {cite:p}`guo2022relational` makes six claims this book can test: RIA's contexts
# cluster by environment better than three other methods', it predicts unseen settings
# better, and it earns higher returns on the pendulum and on HalfCheetah. This chapter puts
# each claim beside our stored runs in one table, says what a student can conclude, and shows
# how to remake one row on a laptop. It trains nothing: every number is read from `results/`.

# %% tags=["hide-input"]
# %matplotlib inline
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import HTML, Markdown, display

from ria_core import (
    ESTIMATE_POINTS,
    MEASURED_NAMES,
    Config,
    FindingsEvidence,
    chapter_card,
    check,
    check_form,
    control_sentences,
    findings_html,
    findings_table,
    findings_verdict_counts,
    gap_shares,
    get_family,
    load_curves,
    load_results,
    paper,
    plot_forest,
    returns_table,
    solutions_enabled,
    sweep_minutes,
)

STUDY = Path("..") / "results" / "study"
RETURNS = Path("..") / "results" / "returns"
BENCH = Path("..") / "bench" / "results" / "study_run-pendulum-ria.json"
evidence = FindingsEvidence(STUDY, RETURNS)  # the stored runs, loaded once
findings = findings_table(STUDY, RETURNS)

# %% tags=["remove-input"]
chapter_card("08_findings")

# %% [markdown]
# **Core:** the findings table, the words it uses and "What a student should conclude". The
# forest plot, the returns table and "How to reproduce one row" can wait for a second reading.
#
# ## The findings
#
# Each row is one claim. "The paper" gives its number; "Ours" gives the mean of our paired
# differences (RIA minus the other method) with its Holm-corrected interval. The words of
# the table are defined in the next section. The verdict reads every comparison behind the
# claim, not only the one printed:
#
# - **supported**: at least one corrected interval excludes 0 on the side the paper predicts,
#   and none on the other side;
# - **contradicted**: at least one excludes 0 on the other side, and none on the paper's;
# - **not shown**: every corrected interval contains 0. This means "not shown at this many
#   seeds", never "equal";
# - **cannot compare**: our runs never reach the regime the paper's number describes.
#
# (A "mixed" verdict, with intervals on both sides, would be possible; no row has one.)
#
# (findings-table)=

# %% tags=["remove-input"]
display(HTML(findings_html(findings)))

# %% tags=["remove-cell"]
# Each verdict the table prints, and the counts the text below quotes.
assert findings["verdict"].to_dict() == {
    "clustering_no_intervention": "supported",
    "clustering_cadm": "not shown",
    "clustering_tmcl": "supported",
    "prediction_error": "contradicted",
    "control_pendulum": "supported",
    "returns_pendulum": "not shown",
    "returns_halfcheetah": "cannot compare",
}, findings["verdict"]
_counts = findings_verdict_counts(findings)
assert (_counts["supported"], _counts["contradicted"], _counts["not shown"]) == (3, 1, 2)
assert _counts["cannot compare"] == 1 and _counts["mixed"] == 0
# Every study row rests on 10 shared seeds; the pendulum's returns pairs on 5.
assert (findings.loc[findings["family"].str.startswith("study"), "n_seeds"] == 10).all()
assert findings.loc["returns_pendulum", "n_seeds"] == 5

# %% [markdown]
# Three rows are supported (two clustering claims and the control), one is contradicted, two
# are not shown (the clustering against CaDM, and the pendulum's returns), and HalfCheetah's
# returns cannot be compared. The clustering claims are read on the pendulum, where the four methods compared
# have 10 seeds each. The research record part of the book reads the study's MuJoCo families
# as well.
#
# ## The words the table uses
#
# **The study** trains each method on the pendulum for 3,000 gradient steps on random-action
# data, with no planner, so it measures contexts and prediction errors but no returns. A run
# is read once: the mean of its measure over its last three learning-curve points.
#
# **kNN accuracy** is the study's primary measure. It asks how often a vote of the five
# nearest contexts $\hat z$ (from other trajectories) names the right setting. Chance is one
# over the number of settings: 11% on the 9 training settings analysed, 6% on the 16 test
# settings.
# "kNN test" is this accuracy on the test settings, and a difference of 0.045 is **4.5
# points**. **ARI** (adjusted Rand index) scores a K-means clustering of $\hat z$ against the
# true settings: 1 for an exact match, 0 for chance. It is the paper's measure.
#
# **A paired difference.** Runs of two methods with the same seed share their training data
# and initial draws. So we compare them seed by seed: $d_s$ is RIA's measure minus the other
# method's at seed $s$. The table gives the mean $\bar d$ over the $n$ shared seeds, and its
# 95% Student-t interval $\bar d \pm t_{0.975,\,n-1}\, s_d / \sqrt n$.
#
# **Holm.** Reading fifteen intervals at once, one or two may exclude 0 by chance alone.
# Holm's step-down correction widens each interval so that the chance of *any* false call
# in the family stays at 5%. The first is widened to the level $1 - 0.05/15$, about 99.7%,
# and later ones a little less. The study's family is its 15 comparisons (three pairs times
# five measures). Each returns table is a family of its own: its ranked pairs.
#
# **The normalised test error.** A model predicts each next state of held-out random-action
# episodes in every test setting. Each state dimension's squared error is divided by the
# variance of that dimension's one-step change in the training data, then averaged. It has
# no unit: 1.0 is an error as large as the spread of the one-step changes seen in training.
# Its mean is dominated by a few test settings far outside the training range: at the final
# step RIA's runs average about 2.1, their median about 0.016. The paper does not define its
# own error metric, so only the order of methods compares.
#
# **Balanced and legacy measurement.** *Balanced* is how the study measures, fixed in the
# library before its runs. It encodes 5 held-out episodes in each of a grid of 9 training
# settings and in every test setting. It scores the kNN accuracy, and K-means with 50
# restarts. It computes prediction errors on every setting, 10 episodes per test setting.
# *Legacy* is how the earlier study measured. It made one K-means fit of the contexts of two
# episodes in each of a few training settings, at each run's final step, and its runs came
# from many code versions. The book's verdicts are the balanced study's.
#
# **On every reading, or fragile.** The study's verdicts are read again four other ways: at
# the final step alone, one curve point earlier, with K-means refitted, and from a rerun on
# two threads (other float rounding). A verdict that changes under any of them is called
# *fragile*.
#
# **The returns runs** run Algorithm 1 at a protocol a CPU affords: 5 iterations (5
# random-action episodes, then 4 rounds of 5 planned episodes) against the paper's 20. Each
# run ends with one episode in every test setting, the same episodes for every method.

# %% tags=["remove-cell"]
# The definitions' numbers, from the library and the stored runs.
_study_cfg = Config.for_scale("study")
assert _study_cfg.measurement == "balanced" and _study_cfg.collect == "random"
assert _study_cfg.iterations == 1 and ESTIMATE_POINTS == 3
assert _study_cfg.analysis_grid == 3 and _study_cfg.analysis_episodes == 5  # 3 x 3 = 9 settings
assert _study_cfg.kmeans_restarts == 50 and _study_cfg.heldout_test_episodes == 10
assert max(load_curves(STUDY).query("env == 'pendulum'")["steps"]) == 3000
_runs = evidence.study_runs
assert (
    round(_runs["chance_train"].mean(), 2) == 0.11 and round(_runs["chance_test"].mean(), 2) == 0.06
)
assert len(get_family("pendulum").settings("test")) == 16
assert len(evidence.study) == 15 and evidence.study["level_corrected"].max() == 1 - 0.05 / 15
# "dominated by a few far settings": every method's mean error is over 20 times its median.
_ratio = _runs["pred_normalised_test_mean"] / _runs["pred_normalised_test_median"]
assert (_ratio.groupby(_runs["method"]).min() > 20).all(), _ratio
_ria = _runs[_runs["method"] == "ria"]
assert round(_ria["pred_normalised_test_mean"].mean(), 1) == 2.1
assert round(_ria["pred_normalised_test_median"].mean(), 3) == 0.016
# Legacy: two episodes per setting (the Config default), in the earlier study's runs.
_earlier = load_results(Path("..") / "results" / "earlier" / "study")
assert Config().analysis_episodes == 2 and (_earlier["measurement"] == "legacy").all()
assert _earlier["code_version"].nunique() > 1
_returns_cfg = Config.for_scale("returns")
assert (_returns_cfg.iterations, _returns_cfg.episodes_per_iteration) == (5, 5)
assert _returns_cfg.eval_episodes_per_setting == 1 and _returns_cfg.eval_settings is None
assert Config.for_scale("paper").iterations == 20
assert findings.loc["returns_pendulum", "extra"]["iterations"] == 5

# %% [markdown]
# ## The paired differences, one by one
#
# {numref}`fig-findings-forest` draws the study's fifteen comparisons behind the first four
# rows. A dot is a mean difference, a thick bar its raw 95% interval, a thin line with caps
# its Holm interval. Green means the corrected interval excludes 0 on the side the paper
# predicts, red the other side, and grey that it contains 0. The labels on the right are
# `ria report`'s words: *agrees* is the table's "supported", *undecided* its "not shown".

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The study's paired differences on the pendulum, RIA minus each method the paper ranks below it, 10 seeds each: one panel per measure, each with its own scale. Higher is better for the kNN accuracy and the ARI, lower for the error.", "name": "fig-findings-forest"}, "image": {"alt": "Forest plot in five panels (kNN accuracy and ARI on the training and test settings, normalised test error). Each panel has three rows, RIA minus no-intervention, CaDM and TMCL, with a dot, a thick raw interval and a thin Holm interval. Six rows are green, one is red (the test error against CaDM) and eight are grey."}}
display(
    plot_forest(
        evidence.study,
        MEASURED_NAMES,
        raw_label="raw 95% interval",
        corrected_label="Holm interval",
    )
)

# %% tags=["remove-cell"]
_v = evidence.study["verdict"].value_counts().to_dict()
assert _v == {"undecided": 8, "agrees": 6, "contradicts": 1}, _v  # the alt text's colours
_red = evidence.study[evidence.study["verdict"] == "contradicts"]
assert list(zip(_red["baseline"], _red["metric"], strict=True)) == [
    ("cadm", "pred_error_norm_test")
]
assert (evidence.study["verdict"] == evidence.study["verdict_raw"]).all()
_tmcl = evidence.study.query("baseline == 'tmcl' and metric != 'pred_error_norm_test'")
assert (_tmcl["verdict"] == "agrees").all()

# %% [markdown]
# Read it row by row. Against TMCL, every clustering interval lies right of 0. Against
# no-intervention only the kNN accuracy moves; the ARIs straddle 0. Against CaDM, every
# clustering interval straddles 0, and the error is red: CaDM's is lower. No verdict changes
# between the raw and the corrected interval here.
#
# ## Returns: where the runs cannot compare
#
# The returns of every method, mean ± std over its seeds, with the paper's figure beside. The
# means use all of a method's seeds (RIA has 10, the methods it is ranked against 5, the
# known-parameters control 4 so far), so the difference of two means here need not equal the
# findings table's paired difference, which uses only the seeds both methods ran:

# %% tags=["hide-input"]
_returns = pd.concat(
    {env: returns_table(evidence.returns(env), env) for env in ("pendulum", "halfcheetah")},
    names=["family", "method"],
)
display(_returns.round(0))
hc = findings.loc["returns_halfcheetah", "extra"]

# %% tags=["remove-cell"]
_hc_means = pd.Series(hc["means"])
assert _hc_means.max() < min(hc["paper_returns"].values())  # the rule: cannot compare
assert round(_hc_means.min()) == -134 and round(_hc_means.max()) == 118
assert [round(hc["paper_returns"][m]) for m in ("pets", "ria")] == [1721, 10859]
assert _hc_means.max() < 0.1 * min(hc["paper_returns"].values())  # "a tenth of"
assert hc["decided"] == ["cadm"] and findings.loc["returns_halfcheetah", "holm_high"] < 0
_pend = findings.loc["returns_pendulum", "extra"]
_p = paper.TEST_RETURNS["pendulum"]
assert min(_pend["means"].values()) > _p["PETS"]  # inside the paper's range: comparable
assert max(_pend["means"].values()) < _p["RIA"]  # every method below the paper's RIA
assert _pend["seeds"]["ria"] == 10 and min(_pend["seeds"].values()) == 5
assert _returns.loc[("pendulum", "known_params"), "seeds"] == 4
_shares = gap_shares(evidence.returns("pendulum"), "pendulum").set_index("method")
assert (_shares["share"] < 0.25).all()  # "none closes more than about a quarter"

# %% [markdown]
# ### The control: can a context show at all?

# %% tags=["remove-input"]
display(Markdown(control_sentences(findings.loc["control_pendulum"])))

# %% tags=["remove-cell"]
_ctrl = findings.loc["control_pendulum"]
assert _ctrl["verdict"] == "supported" and _ctrl["extra"]["status"] == "holds"
assert _ctrl["n_seeds"] == 4 and _ctrl["holm_low"] > 0
assert [round(d) for d in _ctrl["extra"]["differences"]] == [280, 365, 330, 373]
assert "it holds" in control_sentences(_ctrl)
assert all(d > 0 for d in _ctrl["extra"]["differences"])  # "favour the known parameters"
assert findings.loc["returns_pendulum", "verdict"] == "not shown"

# %% [markdown]
# All four control seeds so far favour the known parameters, by 280, 365, 330 and 373, and the
# rule's interval lies above 0: at this budget a context can help the planner, so the
# pendulum's returns row is read. None of its pairs is decided. R6 gives each method's share of
# the known parameters' lead over PETS; none closes more than about a quarter of it. The rule that reads the control, and the shared-data protocol that will give every
# method the same data, were fixed in `results/control_rule.md` before any of their runs.
#
# On HalfCheetah, the method means run from −134 to +118. The paper's returns for the same
# methods run from 1,721 (PETS) to 10,859 (RIA); ours stay below a tenth of the lowest. A
# HalfCheetah that earns about zero has not learned to run in 5 iterations. CaDM's lead over
# RIA there (its Holm interval excludes 0) says which method fails least. It does not test
# the paper's claim, which is about running well. On the pendulum our returns lie inside
# the paper's range, but below its RIA; the control holds there, and no ranked pair is
# decided.
#
# ## What a student should conclude

# %% tags=["remove-input"]
_no = findings.loc["clustering_no_intervention"]
_cadm = findings.loc["clustering_cadm"]
_err = evidence.comparison("cadm", "pred_error_norm_test")
_train = evidence.comparison("no_intervention", "knn_train")
display(
    Markdown(
        "\n".join(
            [
                "1. **The intervention helps the contexts name their setting, a little.** "
                f"RIA's kNN accuracy beats no-intervention's by {100 * _no['mean_diff']:.1f} "
                "points on the unseen test settings, on every reading, and by "
                f"{100 * _train['mean_diff']:.1f} on the training settings (fragile). "
                "The ARI, the paper's measure, does not show it.",
                "2. **RIA clusters better than TMCL on all four measures; against CaDM nothing "
                "is shown.** CaDM's Holm interval, from "
                f"{100 * _cadm['holm_low']:+.1f} to {100 * _cadm['holm_high']:+.1f} points, "
                "contains 0.",
                "3. **CaDM predicts the unseen settings better than RIA**, against the paper: "
                f"its mean normalised error is lower by {_err['mean_diff']:.2f}. The verdict "
                "is fragile (not decided at the final step alone).",
                "4. **On the pendulum a context can help the planner, but the learned ones "
                "barely do.** The true parameters beat no context; none of the ranked pairs "
                "of learned contexts is decided.",
                "5. **HalfCheetah's returns cannot test the paper**: no method learns to run.",
                '6. **"Not shown" is not "equal".** More seeds narrow an interval; a verdict '
                "at 10 seeds can change at 30.",
            ]
        )
    )
)

# %% tags=["remove-cell"]
# 1: the kNN lead over no-intervention on both splits, the test one on every reading, the
# training one fragile; neither ARI decided.
assert _no["extra"]["decided"] == ["knn_train", "knn_test"], _no["extra"]
assert "kNN test (on every reading)" in _no["why"] and "kNN train (fragile" in _no["why"]
assert _train["verdict"] == "agrees" and "Not shown on ARI train and ARI test" in _no["why"]
# 2: all four against TMCL; none against CaDM, whose printed interval contains 0.
assert findings.loc["clustering_tmcl", "n_decided"] == 4 and _cadm["n_decided"] == 0
assert _cadm["holm_low"] < 0 < _cadm["holm_high"]
# 3: CaDM's error lower (RIA minus CaDM above 0), contradicts, fragile at the final step.
assert _err["verdict"] == "contradicts" and _err["mean_diff"] > 0
assert "undecided at the final step alone" in findings.loc["prediction_error", "why"]
# 4: none of the pendulum's ranked pairs decided; the intervals lie below the paper's gaps
# over CaDM and PETS ("smaller than the paper reports").
_pc = evidence.return_comparisons("pendulum").set_index("baseline")
assert findings.loc["returns_pendulum", "n_decided"] == 0
for _b, _name in (("cadm", "CaDM"), ("pets", "PETS")):
    assert _pc.loc[_b, "ci_high_corrected"] < _p["RIA"] - _p[_name], _b
# 5: the HalfCheetah rule (checked above); 6 is a statement about intervals, not an output.
assert findings.loc["returns_halfcheetah", "verdict"] == "cannot compare"

# %% [markdown]
# ## Exercises
#
# **Exercise 1.** Recompute the raw interval behind the first row. `evidence.study_estimates`
# holds one row per pendulum study run, with columns `method`, `seed` and `knn_test`. Take the
# per-seed differences of `knn_test`, `ria` minus `no_intervention`, on the seeds both ran.
# Compute their 95% Student-t interval, $\bar d \pm t_{0.975,\,n-1}\, s_d/\sqrt n$ (with
# `scipy.stats.t.ppf` and `ddof=1`). Store `(low, high)` in `answer_1`, two floats, as a
# fraction (not in points).

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    from scipy import stats

    wide = evidence.study_estimates.pivot_table(index="seed", columns="method", values="knn_test")
    d = (wide["ria"] - wide["no_intervention"]).dropna()
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
    answer_1 = (d.mean() - half, d.mean() + half)

# %%
check_form("answer_1", answer_1, kind="array", shape=(2,), low=-1, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
_row = evidence.comparison("no_intervention", "knn_test")
expected_1 = np.array([_row["ci_low"], _row["ci_high"]])
check(
    "answer_1",
    answer_1,
    expected_1,
    tol=1e-4,
    hint="pair the runs by seed first; t with n - 1 degrees of freedom; s with ddof=1",
)

# %% [markdown]
# Your interval is narrower than the table's Holm interval for the same row: the Holm
# interval is drawn at a higher level, since it is one of fifteen read at once.

# %% tags=["remove-cell"]
assert _row["ci_low_corrected"] < _row["ci_low"] and _row["ci_high"] < _row["ci_high_corrected"]

# %% [markdown]
# **Question 2 (interpretation).** The row "RIA's contexts cluster better than CaDM's" says
# *not shown*. Does it mean that RIA and CaDM cluster the unseen settings equally well? What
# would settle it? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# No. The Holm interval of RIA minus CaDM on the kNN test accuracy runs from −1.7 to +6.1
# points at 10 seeds. It contains 0, but also a lead as large as RIA's +4.5 over
# no-intervention: the data cannot tell these apart. More seeds would narrow the interval
# (its half-width shrinks about like $1/\sqrt n$) until it excludes 0 or sits tightly around
# it.
#
# *Grading guide:* full credit names the interval (or says it contains 0), says "not shown"
# is not "equal", and proposes more seeds.
# :::

# %% tags=["remove-cell"]
# The model answer's numbers.
assert f"{100 * _cadm['holm_low']:+.1f}" == "-1.7" and f"{100 * _cadm['holm_high']:+.1f}" == "+6.1"
assert round(100 * _no["mean_diff"], 1) == 4.5 and _cadm["holm_high"] > _no["mean_diff"]

# %% [markdown]
# **Question 3 (interpretation).** On HalfCheetah, RIA minus CaDM has a Holm interval that
# excludes 0 on CaDM's side. Why does the table say *cannot compare* rather than
# *contradicted*? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# The paper's claim is about agents that run: its returns go from 1,721 to 10,859. Ours
# stay between −134 and +118, so no method has learned to run after 5 of the paper's 20
# iterations. CaDM's lead says which model fails least in that regime, which the paper does
# not claim anything about; more iterations, not more seeds, are needed to test it.
#
# *Grading guide:* full credit compares our returns with the paper's (or says no method
# runs), and says a difference between failing agents does not test the claim.
# :::

# %% [markdown]
# ## How to reproduce one row
#
# The first row needs only two methods of the study. Its first three seeds run on a laptop:
#
# ```bash
# ria sweep --scale study --envs pendulum --methods ria,no_intervention \
#     --seeds 0,1,2 --jobs 2 --out my_study
# ria report my_study
# ```
#
# `ria sweep` skips runs already complete, so a stopped sweep resumes. `ria report` prints
# the kNN accuracies, their paired differences and the Holm intervals. Its Holm family holds
# only this pair's five measures, so its intervals are a little narrower than the table's.
# With 3 seeds they are much wider. The whole row is `--seeds 0,1,2,3,4,5,6,7,8,9`.

# %% tags=["hide-input"]
_three = sweep_minutes(6, 2, BENCH)
_ten = sweep_minutes(20, 2, BENCH)
display(
    Markdown(
        f"How long: one study run took {sweep_minutes(1, 1, BENCH):.0f} minutes on one "
        "thread of the benchmark machine (`bench/results/study_run-pendulum-ria.json`). Two "
        f"at a time on two cores, the 6 runs of 3 seeds take about {_three:.0f} minutes, and "
        f"the 20 runs of the whole row about {_ten:.0f}."
    )
)

# %% tags=["remove-cell"]
assert 15 < _three < 25 and 50 < _ten < 75, (_three, _ten)  # "a laptop affords"

# %% [markdown]
# ## Where the rest is
#
# Everything behind this table is in the research record part of the book: the study's
# design and its robustness readings, the earlier study and what changed, the four root
# causes of the book's first runs, the MuJoCo families, the returns per test group and
# HalfCheetah's, and the ablations.
#
# ## References
#
# - {cite:t}`guo2022relational`: Table 1 and the appendix tables of prediction errors and
#   clustering.
# - {cite:t}`lee2020context` (CaDM) and {cite:t}`seo2020trajectory` (TMCL).
