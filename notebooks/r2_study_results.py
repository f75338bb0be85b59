# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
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
# # Research record: the re-run on the pendulum, and its robustness
#
# The study's re-run (`results/study`) trains RIA and the three methods the paper ranks it
# above, no intervention, CaDM and TMCL, on 10 seeds each at one commit. It measures them the
# {ref}`balanced way <record-measurement>` and reads them by {ref}`the rules fixed before its
# runs <record-rules>`. This page gives its verdicts on the pendulum, the tables behind them,
# and which verdicts survive a second look.

# %% tags=["hide-input"]
# %matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
from IPython.display import Markdown, display

from ria_core import (
    CONVERGED_CHANGE,
    MEASURED_NAMES,
    METHODS,
    check,
    check_form,
    load_results,
    measured_table,
    paper,
    plot_curves,
    plot_forest,
    rerun_drift,
    solutions_enabled,
)
from ria_core.experiment.record_rerun import (
    CORE,
    MUJOCO_PLAN,
    beside_table,
    cadm_gap,
    converged_counts,
    drift_against_spread,
    holdings_text,
    in_short,
    load_rerun,
    mean_curve,
    mujoco_seeds,
    pendulum_runs_text,
    rerun_pairs,
    seeds_per_method,
    setting_errors_table,
    setting_set_scores,
    setting_set_table,
)
from ria_core.experiment.record_text import (
    READINGS,
    answer_sentences,
    cells,
    fragile_list,
    robustness_sentence,
    say,
)

RESULTS = Path("..") / "results"
BALANCED, RERUN = RESULTS / "study", RESULTS / "study_t2"
rerun = load_rerun(BALANCED)
b_runs, balanced, b_answer, robust = rerun.runs, rerun.estimates, rerun.answer, rerun.robust
readings = ["estimate", *(c for c in READINGS if c in robust)]

# %% [markdown]
# (record-answer)=
# ## The answer
#
# The study compares each pair seed by seed on five measures. They are the accuracy with
# which a context names its setting (the primary measure, a k-nearest-neighbour classifier)
# and the ARI of K-means (adjusted Rand index: 1 for a clustering that matches the settings,
# 0 for chance), each on the training and on the test settings, and the test prediction
# error, {ref}`normalised <record-normalised-error>`. Each row of the figure is one
# comparison: the mean of the per-seed differences (RIA minus the other, a dot), its raw 95%
# Student-t interval (thick bar) and the same interval corrected by Holm for reading fifteen
# at once (thin line with caps; {ref}`record-intervals`). Green: the interval excludes 0 on
# the side the paper predicts. Red: on the other side. Grey: it contains 0, "not shown at
# this many seeds", not "equal". Higher is better for an accuracy or an ARI, lower for an
# error. The number after a pair is its count of shared seeds. Accuracies are fractions: a
# difference of 0.06 is 6 points.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The re-run's fifteen comparisons on the pendulum: RIA minus no intervention, CaDM and TMCL on five measures, 10 shared seeds each. Dot: mean paired difference; thick bar: raw 95% t interval; thin capped line: Holm-corrected interval; colour: the verdict of the corrected interval.", "name": "fig-record-rerun-forest"}, "image": {"alt": "Forest plot with one row per pair and measure. Against no intervention the kNN rows are green, right of zero; against TMCL the four clustering rows are green; against CaDM the test-error row is red; the other rows are grey and cross zero."}}
display(
    plot_forest(
        b_answer,
        MEASURED_NAMES,
        raw_label="raw 95% interval",
        corrected_label="Holm-corrected interval",
    )
)
plt.close("all")

# %% tags=["hide-input"]
display(Markdown(in_short(b_answer, b_runs)))

# %% [markdown]
# The same, comparison by comparison, generated from the figure's table (so they cannot
# disagree with it), then which of them hold under every reading:

# %% tags=["hide-input"]
display(Markdown(answer_sentences(b_answer, MEASURED_NAMES)))
display(
    Markdown(
        robustness_sentence(robust, section='section "Does the verdict survive a second look?"')
    )
)

# %% tags=["remove-cell"]
# The whole family: three pairs x five measures, 10 shared seeds each, every pair on one
# dataset, each corrected interval containing its raw one.
assert set(b_answer["baseline"]) == {"no_intervention", "cadm", "tmcl"}, b_answer
assert set(b_answer["method"]) == {"ria"} and len(b_answer) == 15, b_answer
assert (b_answer["n_seeds"] == 10).all(), b_answer["n_seeds"]
assert b_answer["unpaired_seeds"].map(len).eq(0).all()
assert (b_answer["ci_low_corrected"] <= b_answer["ci_low"]).all()
assert (b_answer["ci_high_corrected"] >= b_answer["ci_high"]).all()
# "In short": the kNN lead over no_intervention on both splits; over TMCL on all four
# clustering measures; CaDM's test error lower than ria's; nothing else decided.
B_AGREES = {("no_intervention", "knn_train"), ("no_intervention", "knn_test")}
B_AGREES |= {("tmcl", m) for m in ("knn_train", "knn_test", "ari_train", "ari_test")}
assert cells(b_answer, "verdict", "agrees") == B_AGREES, b_answer
assert cells(b_answer, "verdict", "contradicts") == {("cadm", "pred_error_norm_test")}
assert (b_answer["verdict"] == b_answer["verdict_raw"]).all()  # "every verdict is the same"
_d = b_answer.set_index(["baseline", "metric"])["mean_diff"]
assert (_d[[("no_intervention", "knn_train"), ("no_intervention", "knn_test")]] > 0).all(), _d
assert _d["cadm", "pred_error_norm_test"] > 0  # CaDM's test error lower on average
# What holds on every reading: the test-settings kNN lead over no_intervention and TMCL, and
# the training-settings ARI lead over TMCL; the other four decided verdicts are fragile
# ("two of them fragile" against TMCL; "not at the final step alone" for the others).
_decided_rows = robust[robust["estimate"] != "undecided"]
_holding = _decided_rows[~_decided_rows["fragile"]]
_fragile_rows = _decided_rows[_decided_rows["fragile"]]
assert cells(_holding, "estimate", "agrees") == {
    ("no_intervention", "knn_test"),
    ("tmcl", "knn_test"),
    ("tmcl", "ari_train"),
}, _holding
assert cells(_fragile_rows, "estimate", "agrees") == {
    ("no_intervention", "knn_train"),
    ("tmcl", "knn_train"),
    ("tmcl", "ari_test"),
}, _fragile_rows
assert cells(_fragile_rows, "estimate", "contradicts") == {("cadm", "pred_error_norm_test")}
assert (_fragile_rows["final"] == "undecided").all()  # each fragile at the final step alone
assert not (robust.loc[robust["estimate"] == "undecided", readings] != "undecided").any().any()

# %% [markdown]
# What the re-run holds beside these four methods (the MuJoCo families are read in
# {doc}`r5_mujoco`, the earlier study in {doc}`r3_earlier_study`):

# %% tags=["hide-input"]
mujoco = mujoco_seeds(BALANCED)
display(
    Markdown(
        holdings_text(
            mujoco,
            mujoco_link="the MuJoCo page of this record",
            earlier_link="the earlier study",
        )
    )
)

# %% tags=["remove-cell"]
# The re-run holds every pendulum method (10 seeds for the core four, 5 for the rest; the
# M = 1 pair at 10); tmcl_no_adapt differs from tmcl only when planning, which the study does
# not; ria_backward and known_params are not among the study's methods.
_b_seeds = b_runs.groupby("method")["seed"].nunique()
_not_studied = {"tmcl_no_adapt", "ria_backward", "known_params"}
assert set(_b_seeds.index) == set(METHODS) - _not_studied, _b_seeds
assert (_b_seeds[list(CORE)] == 10).all(), _b_seeds
assert (_b_seeds.drop(list(CORE)) == 5).all(), _b_seeds
assert (load_results(RESULTS / "study_m1").groupby("method")["seed"].nunique() == 10).all()
# The MuJoCo part: the methods and seeds of results/study.sh's last two lines, all stored.
_mujoco_runs = load_results(BALANCED).query("env != 'pendulum'")
assert set(_mujoco_runs["env"]) <= {"halfcheetah", "cripple_halfcheetah"}, set(_mujoco_runs["env"])
assert set(_mujoco_runs["method"]) <= set(MUJOCO_PLAN), set(_mujoco_runs["method"])
assert all(s == MUJOCO_PLAN for s in mujoco.values()), mujoco

# %% [markdown]
# (record-rerun-tables)=
# ## The tables behind the verdicts

# %% tags=["hide-input"]
display(Markdown(pendulum_runs_text(b_runs)))

# %% tags=["remove-cell"]
# The sentence above, against the table below: ten methods, 70 runs, the core four at 10 seeds.
_per_method = seeds_per_method(b_runs)
assert len(_per_method) == 10 and sum(_per_method.values()) == len(b_runs) == 70, _per_method
assert set(rerun.estimates["method"]) == set(_per_method)

# %% [markdown]
# Each cell is the mean ± std over seeds of the run estimates (the mean over the last three
# curve points); the test error is {ref}`normalised <record-normalised-error>`:

# %% tags=["hide-input"]
display(measured_table(balanced, "pendulum"))
converged = converged_counts(balanced)
say(
    f"converged (moved by less than {CONVERGED_CHANGE:.0%} over the last 20% of the steps), "
    f"of {len(balanced)} runs: "
    + ", ".join(f"{MEASURED_NAMES[m]} {n}" for m, n in converged.items())
)

# %% [markdown]
# Two things the rules promise beside the table, at each run's final step. First, how far
# the ARI moves between K-means solutions within 2% of the best inertia (the range over
# those near-ties, mean over seeds). Second, the median of the normalised test error beside
# its mean; the mean is dominated by a few far settings (below):

# %% tags=["hide-input"]
beside = beside_table(b_runs)
display(beside.map("{:.3g}".format))

# %% tags=["remove-cell"]
# "dominated by a few far settings": the mean is many times the median for every method.
assert (beside["test error (norm.), mean"] > 20 * beside["test error (norm.), median"]).all()
_ctx = beside["ARI train, near-tie min"].notna()
assert (
    beside.loc[_ctx, "ARI train, near-tie max"] >= beside.loc[_ctx, "ARI train, near-tie min"]
).all()
# "Not every run has converged": the word "flat" is not used of these runs.
assert min(converged.values()) < len(balanced), converged
# "TMCL clusters least": the lowest mean on every clustering measure.
_means = balanced.groupby("method")[["knn_train", "knn_test", "ari_train", "ari_test"]].mean()
assert (_means.idxmin() == "tmcl").all(), _means

# %% [markdown]
# Not every run has converged on every measure by the criterion fixed above (the counts
# printed), so none of them is called flat here. Their learning curves, one line per method
# (the mean over seeds, the band from the lowest to the highest seed), are in
# {numref}`fig-record-rerun-curves`.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The re-run's learning curves on the pendulum: the ARI of the nine training settings (left) and the raw test error (right) against gradient steps, one line per method (mean over seeds, band from the lowest to the highest seed). Each run's estimate is the mean of its last three points.", "name": "fig-record-rerun-curves"}, "image": {"alt": "Two line plots against gradient steps up to 3,000, one coloured line with a shaded band per method. Left: the training-settings ARI rises for most methods, TMCL's lowest. Right: the test prediction error on a log scale falls early and flattens."}}
_fig = plot_curves(BALANCED, "pendulum")
_fig.suptitle("the re-run (results/study), " + _fig.get_suptitle())
display(_fig)
plt.close("all")

# %% [markdown]
# TMCL clusters least on every clustering measure (the table above). That is where its four
# verdicts in the figure come from.
#
# **Where CaDM's lower test error comes from.** Per test setting, the normalised one-step
# error (the mean over the ten seeds of each method). CaDM's is the lowest of the four core
# methods' in most settings, the two that dominate the mean (length 0.2, far below the
# training range) included. But those two also supply most of the gap between `ria`'s mean
# and CaDM's (the line under the table). So the verdict on the mean rests mostly on them,
# while CaDM's lead in the other settings is smaller and broad:

# %% tags=["hide-input"]
per_setting = setting_errors_table(BALANCED)
gap = cadm_gap(per_setting)
display(per_setting[list(CORE)].map("{:.3g}".format))
say(
    f"CaDM's error is below ria's in {gap['lower']} of the {len(per_setting)} test settings; "
    f"the median ratio CaDM / ria is {gap['median_ratio']:.2f}; the two settings with ria's "
    f"largest errors ({', '.join(gap['extreme'])}) make {gap['extreme_share']:.0%} of the "
    "summed gap ria - CaDM"
)

# %% tags=["remove-cell"]
assert gap["lower"] >= 12 and len(per_setting) == 16, (gap, len(per_setting))
_lowest = per_setting[list(CORE)].idxmin(axis=1)
assert (_lowest == "cadm").sum() > len(per_setting) / 2, _lowest.value_counts()
assert (per_setting.loc[gap["extreme"], "cadm"] < per_setting.loc[gap["extreme"], "ria"]).all()
assert all("length 0.2" in name for name in gap["extreme"]), gap["extreme"]
assert gap["extreme_share"] > 0.75, gap  # "most of the gap"
assert gap["median_ratio"] < 1  # "smaller and broad"

# %% [markdown]
# (record-robustness)=
# ## Does the verdict survive a second look?
#
# The same comparisons read four other ways, beside the estimator fixed before the runs
# (`estimate`, the mean of the last three curve points): at the final step alone (`final`),
# one curve point earlier (`neighbour`), with K-means refitted from other random starts
# (`refit`), and with six runs made again with other float rounding (`rerun`). The rerun is
# `ria` and `no_intervention`, seeds 0-2, trained on two threads instead of one
# (`--threads 2`): the same data, summed in another order, as another CPU would sum it. Its
# reading puts those six runs in place of their originals.
# `ria report results/study --robustness --rerun results/study_t2` makes the table and
# stores it in `pendulum/robustness.json`.

# %% tags=["hide-input"]
display(
    robust.assign(measure=robust["metric"].map(MEASURED_NAMES)).set_index(
        ["method", "baseline", "measure"]
    )[readings + ["fragile"]]
)
display(Markdown(fragile_list(robust, readings, MEASURED_NAMES)))

# %% tags=["remove-cell"]
assert robust.attrs["rerun_folder"] == "study_t2" and "rerun" in robust
_r = robust.set_index(["baseline", "metric"])
fragile = robust[robust["fragile"]]
# "fragile", the four of them in the same way: each holds on the study's estimator and one
# point earlier, not at the final step alone.
FRAGILE = {("no_intervention", "knn_train"), ("tmcl", "knn_train"), ("tmcl", "ari_test")}
FRAGILE |= {("cadm", "pred_error_norm_test")}
assert cells(fragile, "fragile", True) == FRAGILE, fragile
assert (fragile["final"] == "undecided").all() and (
    fragile["neighbour"] == fragile["estimate"]
).all()
# "the refit reading is the final step's": its kNN accuracy is the final reading's, unrefitted
_knn = robust[robust["metric"].str.startswith("knn")]
assert (_knn["refit"] == _knn["final"]).all(), _knn
# The rerun reading changes one verdict: the lead over TMCL on the training-settings kNN.
assert cells(robust, "rerun", "undecided") - cells(robust, "estimate", "undecided") == {
    ("tmcl", "knn_train")
}
assert (robust["rerun"] != robust["estimate"]).sum() == 1
_holds = {("no_intervention", "knn_test"), ("tmcl", "knn_test"), ("tmcl", "ari_train")}
for _cell in _holds:
    assert (_r.loc[_cell, readings] == "agrees").all(), _cell

# %% [markdown]
# So four of the seven decided verdicts are **fragile**, all in the same way. Each holds on
# the mean of the last three curve points, the estimator fixed before the runs, and one point
# earlier, but not at the final step alone, whose interval reaches 0. (The refit reading is
# the final step with the ARIs' K-means refitted. The kNN accuracy involves no K-means, so
# under it the kNN verdicts are the final step's.) One of the four, the lead over TMCL on
# the training-settings kNN accuracy, also fails the rerun reading. That reading puts three
# reruns of `ria` in place of their originals against TMCL's unchanged runs. Three verdicts
# hold on every reading: the kNN accuracy's lead of `ria` on the test settings, which no run
# trained on, over `no_intervention` and over TMCL, and its lead over TMCL on the
# training-settings ARI.
#
# **What another machine gives.** How far the six reruns moved from their originals, per
# measure (`rerun_drift`), beside the spread of the same measure between the ten seeds of a
# method (the standard deviation, averaged over the two methods):

# %% tags=["hide-input"]
drift = rerun_drift(BALANCED, RERUN)
drift = drift[drift["env"] == "pendulum"]
drift_table = drift_against_spread(drift, balanced)
_pairs = rerun_pairs(RERUN, BALANCED, b_runs)
print(
    f"{len(_pairs)} reruns ({', '.join(sorted(set(_pairs['method'])))}; seeds "
    f"{', '.join(str(s) for s in sorted(set(_pairs['seed'])))}): threads "
    f"{sorted(set(_pairs['threads_rerun']))} against {sorted(set(_pairs['threads']))}, "
    f"same data: {bool((_pairs['data_digest_rerun'] == _pairs['data_digest']).all())}"
)
display(drift_table.map("{:.3g}".format))

# %% tags=["remove-cell"]
assert len(_pairs) == 6 and (_pairs["data_digest_rerun"] == _pairs["data_digest"]).all()
assert (_pairs["threads_rerun"] == 2).all() and (_pairs["threads"] == 1).all()
assert _pairs["commit_rerun"].eq(_pairs["commit"]).all()  # same code, other rounding
assert (drift["drift"] != 0).all()  # "every measure of every rerun moved"
_ratio = drift_table["median / std"]
_clustering = [MEASURED_NAMES[m] for m in ("knn_train", "knn_test", "ari_train", "ari_test")]
assert _ratio[_clustering].between(0.5, 1.25).all(), _ratio  # "from half to about once"
assert _ratio[MEASURED_NAMES["pred_error_norm_test"]] < 0.2, _ratio  # "a small part"

# %% [markdown]
# Every measure of every rerun moved. A run is bit for bit the same only at the thread count
# and on the kind of CPU that made it (`ria verify` checks that), not on another. On the
# clustering measures a rerun's typical move is comparable to the spread between seeds (from
# about half of it to about once, the last column). On the test error it is a small part of
# it. So a reader who reruns a stored config on another machine should expect each run's
# clustering numbers to differ as if it were another seed. What may carry over are the
# verdicts that do not hang on a few runs. With six reruns in place of their originals (a
# third of the central pair's runs), one verdict of the fifteen changed (the `rerun` column
# above), one already fragile at the final step. A full rerun on another machine, which this
# check does not make, could move the other fragile ones too. The three verdicts that hold
# on every reading are the ones to expect.

# %% [markdown]
# (record-ari-gap)=
# ## Why `ria`'s ARI is not the paper's 0.937
#
# The paper reports an ARI of 0.937 for RIA on the pendulum without saying which settings it
# clustered. The re-run's `ria` scores about 0.56 on its nine training settings (the
# estimator; about 0.58 at the final step, whose contexts are the ones stored and re-scored
# below). Three things differ that can be measured here: **which settings** are clustered,
# **how many steps** the model trained, and **what data** the contexts come from. The first
# is measured from the stored contexts of each `ria` run at its final step (`contexts.npz`:
# five held-out random-action episodes per setting, ten contexts each). They are re-scored
# on smaller sets of the nine training settings by the study's own measure
# (`context_measures`: K-means best of 50 restarts, with the study's K-means seed, and the
# kNN accuracy). The first row re-scores all nine and must give each run's stored
# final-step ARI:

# %% tags=["hide-input"]
_ria_seeds = sorted(balanced.loc[balanced["method"] == "ria", "seed"].astype(int))
setting_sets = setting_set_scores(BALANCED, _ria_seeds)
display(setting_set_table(setting_sets).round(3))
_ria_curve = mean_curve(BALANCED, "ria")
say(
    "ria's mean training-settings ARI along its learning curve (nine settings, best of 50 "
    "restarts): "
    + ", ".join(f"{_ria_curve[s]:.2f} at {s:,.0f}" for s in (1000.0, 1800.0, 2400.0, 3000.0))
    + " steps"
)

# %% tags=["remove-cell"]
# Row one is the study's own final-step ARI, run by run.
_stored_final = b_runs[b_runs["method"] == "ria"].set_index("seed")["cluster_train_ari"]
_nine = setting_sets[setting_sets["settings"] == "all nine (the study's)"]
assert len(_nine) == 10, _nine
assert all(abs(r["ari"] - _stored_final[r["seed"]]) < 1e-12 for _, r in _nine.iterrows())
_ari_of = setting_sets.groupby("settings", sort=False)["ari"].mean()
_paper_ari = paper.CLUSTERING["pendulum"]["RIA"]["ari"]
_small = _ari_of.drop("all nine (the study's)")
assert round(_ari_of["all nine (the study's)"], 2) == 0.58, _ari_of  # "about 0.58"
assert round(balanced.loc[balanced["method"] == "ria", "ari_train"].mean(), 2) == 0.56
assert (_small > 0.8).all(), _small  # "above 0.8 on every smaller set"
assert _ari_of.filter(like="diagonal").iloc[0] > _paper_ari - 0.01, _ari_of  # "the paper's"
assert _ari_of.filter(like="opposite").iloc[0] > _paper_ari, _ari_of
assert (setting_sets.groupby("settings")["knn"].mean().drop("all nine (the study's)") > 0.95).all()
# "still rising": by more than 0.05 over the last 1,200 steps, so more steps would add some.
assert _ria_curve[3000.0] - _ria_curve[1800.0] > 0.05, _ria_curve
assert _ria_curve[3000.0] < 0.65, _ria_curve

# %% [markdown]
# **Which settings decide most of the gap.** The same contexts score above 0.8 on every
# smaller set of the nine. On three settings along the diagonal, or two opposite corners,
# they reach the paper's 0.937 (the table). What pulls the study's ARI down is that its nine
# settings are neighbours, 0.25 apart in mass and in length, and K-means must cut between
# every pair of them. The kNN accuracy, which only asks whether a context's nearest
# neighbours share its setting, is above 0.95 on every smaller set. So our 0.58 and the
# paper's 0.937 measure different tasks until the paper's settings are known. The paper's
# t-SNE figure suggests settings farther apart (masses 0.5 and 1.3 among them). **How many
# steps** accounts for some of the rest: `ria`'s mean ARI on the nine settings was still
# rising over the last 1,200 of its 3,000 steps (the line under the table), against the
# paper's far longer training (chapter 5). **What data** cannot be measured here: the paper
# does not say which episodes its contexts were encoded from; ours are held-out
# random-action episodes.

# %% [markdown]
# (record-rerun-summary)=
# ## What the re-run says
#
# Read together, on the pendulum (each claim is one of the verdicts on this page or on the
# {doc}`ablations page <r7_ablations>`, asserted in the hidden cells beside them):
#
# - **RIA's intervention makes the contexts name their setting more often** than the same
#   model without it, on the training and on the unseen test settings (the kNN accuracy).
#   The ARI and the test prediction error do not show it. Without the future segment the
#   lead shows on all four clustering measures. On the training settings' kNN accuracy it is
#   then about four times as large.
# - **Against the baselines**, RIA clusters better than TMCL on every clustering measure.
#   It does not cluster measurably better than CaDM, whose one-step test error is lower than
#   RIA's (the paper's ranking reversed, though not at the final step alone).
# - **Of the seven decided verdicts on the pairs the paper ranks, three hold on every other
#   reading**; four are fragile, each undecided at the final step alone.
# - **The ARI's distance to the paper's 0.937** depends first on which settings are
#   clustered. The same contexts reach it on two or three settings far apart (sets chosen
#   here to show that; the paper does not say which it clustered), and the ARI was still
#   rising at 3,000 steps.
# - **The heads, the dist loss and the oracle** make no difference that five seeds show, but
#   for the symmetric head's test-settings ARI.

# %% [markdown]
# ## Exercise
#
# **Exercise 1.** A difference of means means little unless it exceeds the spread over
# seeds. From the run estimates `balanced` (column `knn_train`), decide whether `ria`'s mean
# training-settings kNN accuracy exceeds `no_intervention`'s by more than the larger of
# their two standard deviations over seeds (pandas' `std`, `ddof=1`). This is a crude check,
# which the paired intervals above refine. Store True or False in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    _knn = balanced.groupby("method")["knn_train"]
    _means, _stds = _knn.mean(), _knn.std()
    answer_1 = bool(
        _means["ria"] - _means["no_intervention"] > max(_stds["ria"], _stds["no_intervention"])
    )

# %%
check_form("answer_1", answer_1, kind=bool)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
_g = balanced.groupby("method")["knn_train"]
_spread = max(_g.std()["ria"], _g.std()["no_intervention"])
expected_1 = bool(_g.mean()["ria"] - _g.mean()["no_intervention"] > _spread)
check(
    "answer_1",
    answer_1,
    expected_1,
    hint="compare the gap of the two means with the larger of their two standard deviations",
)

# %% [markdown]
# **Question 2 (interpretation).** Both the crude check of Exercise 1 and the paired
# interval call `ria`'s lead over `no_intervention` on the training-settings kNN accuracy,
# yet the robustness table calls that verdict fragile. What does "fragile" mean here? And
# what does the paired interval compare the gap with, that lets it decide gaps the crude
# check cannot? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# Fragile means the verdict does not hold under every other reading: read at the final step
# alone its Holm interval reaches 0 (the robustness table's `final` column says
# *undecided*), though it holds on the estimator and one curve point earlier. The crude
# check compares the gap (about 0.061) with one seed's spread (about 0.029), while the
# interval compares it with the standard error of the mean per-seed difference, about
# 0.029 / √10 ≈ 0.009, times a t quantile; with more seeds that error shrinks, the spread
# does not.
# Full credit: names the final-step reading (not "the interval is wide"), and says the
# interval scales the spread of the differences by the square root of the seed count.
# :::

# %% tags=["remove-cell"]
# The model answer's numbers: the fragile verdict is undecided at the final step alone; the
# gap, the larger spread over seeds, the spread of the paired differences and its error.
_row = robust.set_index(["baseline", "metric"]).loc[("no_intervention", "knn_train")]
assert _row["fragile"] and _row["final"] == "undecided" and _row["estimate"] == "agrees", _row
_wide = balanced.pivot_table(index="seed", columns="method", values="knn_train")
_diff = _wide["ria"] - _wide["no_intervention"]
assert round(_diff.mean(), 3) == 0.061 and len(_diff) == 10, _diff
assert round(max(_wide["ria"].std(ddof=1), _wide["no_intervention"].std(ddof=1)), 3) == 0.029
assert round(_diff.std(ddof=1), 3) == 0.029 and round(_diff.std(ddof=1) / 10**0.5, 3) == 0.009
