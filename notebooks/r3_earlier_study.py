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
# # Research record: the earlier study, and what changed
#
# Before the re-run, the same methods and variants, and the two MuJoCo families, were
# trained at the same preset and measured the {ref}`legacy way <record-measurement>`. That
# is one K-means fit (10 restarts) of the contexts of two episodes in each of five training
# settings and one test setting per group, at each run's final step, with prediction errors
# on the first settings of a split; its runs came from many commits
# ({ref}`record-provenance`). Where its verdicts differ from the re-run's, the book's answer
# is the re-run's. This page keeps the earlier study as the record of what that measurement
# said, and says which verdicts changed and why. Its MuJoCo families are on
# {doc}`r5_mujoco`, its ablations on {doc}`r7_ablations`.

# %% tags=["hide-input"]
# %matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from IPython.display import Markdown, display

from ria_core import (
    MEASURED,
    Config,
    as_text,
    mean_std_table,
    plot_curves,
    plot_forest,
    prediction_table,
    study_clustering_table,
)
from ria_core.experiment.record_earlier import (
    METRIC_NAMES,
    SHARED_NAMES,
    ari_levels,
    curve_means,
    earlier_answer,
    levels_text,
    load_earlier,
    verdict_changes,
)
from ria_core.experiment.record_rerun import load_rerun
from ria_core.experiment.record_text import (
    answer_sentences,
    cells,
    corrected_width,
    narrow,
    say,
    verdict_sentences,
)

RESULTS = Path("..") / "results"
STUDY = RESULTS / "earlier" / "study"
study, study_m1 = load_earlier(RESULTS)
comparisons, corrected, answer = earlier_answer(study)
rerun = load_rerun(RESULTS / "study")
b_answer, balanced = rerun.answer, rerun.estimates

# %% [markdown]
# ## Its answer
#
# The earlier study's answer to the same question as the re-run's, on its five metrics: the
# ARI on the training, test and pooled settings, and the raw test and train prediction
# errors. The same Holm correction runs over its fifteen comparisons
# ({numref}`fig-record-earlier-forest`).

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The earlier study's fifteen comparisons on the pendulum (legacy measurement): RIA minus no intervention, CaDM and TMCL on three ARIs and two raw prediction errors, 10 shared seeds each. Dot: mean paired difference; thick bar: raw 95% t interval; thin capped line: Holm-corrected interval.", "name": "fig-record-earlier-forest"}, "image": {"alt": "Forest plot with one row per pair and metric. Two rows are green after correction, RIA against CaDM on the training-settings ARI and against TMCL on the train error; every other corrected interval crosses zero."}}
display(
    plot_forest(
        answer,
        METRIC_NAMES,
        raw_label="raw 95% interval",
        corrected_label="Holm-corrected interval",
    )
)
plt.close("all")

# %% tags=["hide-input"]
display(Markdown(answer_sentences(answer, METRIC_NAMES)))

# %% tags=["remove-cell"]
# The figure's table is the page's: the same comparisons and numbers, Holm's verdicts.
_keys = ["method", "baseline", "metric", "n_seeds", "mean_diff", "ci_low", "ci_high"]
_keys += ["ci_low_corrected", "ci_high_corrected"]
pd.testing.assert_frame_equal(corrected[_keys], comparisons[_keys])
assert (corrected["verdict_raw"] == comparisons["verdict"]).all()
# Four methods, 10 seeds each, five metrics: fifteen comparisons, each corrected interval
# containing its raw one, at levels of 99.6-99.7%.
assert set(answer["baseline"]) == {"no_intervention", "cadm", "tmcl"}, answer
assert set(answer["method"]) == {"ria"} and len(answer) == 15, answer
assert (answer["n_seeds"] == 10).all(), answer["n_seeds"]
assert (answer["ci_low_corrected"] <= answer["ci_low"]).all()
assert (answer["ci_high_corrected"] >= answer["ci_high"]).all()
assert answer["level_corrected"].between(0.996, 0.997).all(), answer["level_corrected"]
# What the sentences say: after correction RIA's lead holds over CaDM on training-settings
# clustering and over TMCL on train error only; nothing is reversed; nothing over
# no_intervention. The raw reading (that of the text below): ria vs no_intervention agrees on
# the test error only, the pooled ARI separates RIA from TMCL only, and one raw interval
# (CaDM's train error) contradicts the paper.
assert cells(answer, "verdict", "agrees") == {("cadm", "ari_train"), ("tmcl", "pred_error_train")}
assert not cells(answer, "verdict", "contradicts")
assert cells(answer, "verdict_raw", "agrees") >= cells(answer, "verdict", "agrees")
_raw_lead = answer[answer["baseline"] == "no_intervention"].set_index("metric")["verdict_raw"]
assert _raw_lead[_raw_lead != "undecided"].to_dict() == {"pred_error_test": "agrees"}
assert {b for b, m in cells(answer, "verdict_raw", "agrees") if m == "ari_both"} == {"tmcl"}
assert cells(answer, "verdict_raw", "contradicts") == {("cadm", "pred_error_train")}
_changed = answer[answer["verdict"] != answer["verdict_raw"]]
assert len(_changed) == 6 and (_changed["verdict"] == "undecided").all(), _changed

# %% [markdown]
# ## In detail: does RIA cluster the environments better?
#
# The earlier study trained every model for 3,000 gradient steps (the budget chapter 5 chose
# from two pilot runs; the learning curves below show how far each method's measures still
# moved by then). It then measured what the paper's clustering and prediction-error tables
# measure, the legacy way. Its preset, the re-run's too, from the library:

# %% tags=["hide-input"]
study_cfg = Config.for_scale("study")
say(
    f"study: {study_cfg.iterations} x {study_cfg.episodes_per_iteration} random-action episodes, "
    f"{study_cfg.epochs_per_iteration} epochs x {study_cfg.steps_per_epoch} steps = "
    f"{study_cfg.epochs_per_iteration * study_cfg.steps_per_epoch} gradient steps, batch "
    f"{study_cfg.batch_size}, beta {study_cfg.beta}, future segment M = "
    f"{study_cfg.future_length}, returns evaluated: {study_cfg.eval_returns}"
)

# %% tags=["remove-cell"]
assert study_cfg.gradient_steps(200) == 3000 and study_cfg.future_length == 5
assert not study_cfg.eval_returns

# %% [markdown]
# ### Clustering, three ways
#
# The paper's clustering table does not say which settings it clustered. We give three
# answers: the contexts of the training settings only, of the test settings only, and both
# pooled (5 training settings and one setting per test group, so K-means asks for nine
# clusters for the pendulum). Each cell is the mean ± std over seeds; the row `paper` under
# a method is the paper's figure. The paper's homogeneity column holds only 0 or 1 and is
# unreliable (chapter 7), so it is left out here (`ria report` prints it).

# %% tags=["hide-input"]
for split in ("train", "test", "both"):
    display(Markdown(f"**pendulum, clustering of z_hat, {split} settings**"))
    display(as_text(study_clustering_table(study, "pendulum", split)).drop(columns="homogeneity"))

# %% [markdown]
# ### Prediction error
#
# One-step MSE on held-out random-action transitions of the training and the (unseen) test
# settings. The paper reports only the test error, in a space it does not define: compare the
# order of methods, not the scale.

# %% tags=["hide-input"]
display(as_text(prediction_table(study, "pendulum"), fmt=".2e"))

# %% [markdown]
# ### Its paired differences, from raw intervals
#
# The earlier study's comparisons as this book read them before the re-run, from the raw 95%
# Student-t intervals ({ref}`record-intervals`):

# %% tags=["hide-input"]
display(narrow(comparisons))
ranked = comparisons[comparisons["paper_ranks"]]
tally = ranked["verdict"].value_counts()
print(
    f"pairs the paper ranks: {len(ranked)} comparisons; read from raw 95% intervals: "
    + ", ".join(f"{v}: {n}" for v, n in tally.items())
)

# %% [markdown]
# The same raw-interval verdicts as sentences, generated from the table above (the figure
# reads the Holm-corrected ones, which call fewer):

# %% tags=["hide-input"]
display(Markdown(verdict_sentences(comparisons, METRIC_NAMES)))

# %% [markdown]
# ### Learning curves
#
# Every study run records its learning curve (`Config.curve_points`): the ARI of the
# training settings' contexts and the test prediction error after evenly spaced epochs
# ({numref}`fig-record-earlier-curves`).

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The earlier study's learning curves on the pendulum: training-settings ARI (left) and test prediction error (right) against gradient steps, one line per method (mean over seeds, band from min to max).", "name": "fig-record-earlier-curves"}, "image": {"alt": "Two line plots against gradient steps up to 3,000, one coloured line with a band per method. Left: CaDM's ARI falls over the last third while TMCL's still rises and RIA's stays level. Right: the test errors fall early and flatten."}}
fig = plot_curves(STUDY, "pendulum")
fig.suptitle("the earlier study (results/earlier/study), " + fig.get_suptitle())
display(fig)
plt.close("all")

# %% tags=["hide-input"]
means = curve_means(STUDY)
for method in ("ria", "cadm", "tmcl"):
    say(
        f"{method}: mean training-settings ARI {means.loc[1800.0, method]:.2f} at 1,800 "
        f"steps, {means.loc[3000.0, method]:.2f} at 3,000"
    )

# %% [markdown]
# Not every method has levelled off by 3,000 steps. `ria`'s mean ARI is about where it was
# at 1,800 steps, but CaDM's falls over the last third of the run and TMCL's still rises
# (the lines above). So any verdict on CaDM's or TMCL's ARI depends on the step it is read
# at: `ria`'s lead over CaDM at the final step, in the comparisons above, comes from that
# late fall. The re-run reads every run at the mean of its last three curve points instead,
# and counts which runs converged ({doc}`r2_study_results`).

# %% tags=["remove-cell"]
assert abs(means.loc[3000.0, "ria"] - means.loc[1800.0, "ria"]) < 0.03  # "about where it was"
assert means.loc[3000.0, "cadm"] < means.loc[1800.0, "cadm"] - 0.15  # "falls"
assert means.loc[3000.0, "tmcl"] > means.loc[1800.0, "tmcl"] + 0.1  # "still rises"
# "ria's lead over CaDM at the final step comes from that late fall": small at 1,800 steps.
assert means.loc[1800.0, "ria"] - means.loc[1800.0, "cadm"] < 0.1
assert means.loc[3000.0, "ria"] - means.loc[3000.0, "cadm"] > 0.2

# %% [markdown]
# (record-what-changed)=
# ## What changed from the earlier study
#
# The earlier study's figure compared the same pairs on the ARIs and the raw test error. The
# re-run reads the ARIs on nine training settings and every test setting, best of 50 K-means
# restarts, averaged over three curve points, and the error on every setting. Verdict by
# verdict, on the measures both have:

# %% tags=["hide-input"]
changes = verdict_changes(answer, b_answer, {"no_intervention", "cadm", "tmcl"})
display(changes)
changed = changes[changes["earlier study"] != changes["re-run"]]
cadm_ari = mean_std_table(balanced, "ari_train", "pendulum")["mean"]
old_cadm_ari = mean_std_table(study, "cluster_train_ari", "pendulum")["mean"]

# %% tags=["remove-cell"]
# Four verdicts changed, two against CaDM: the training-settings ARI lead is undecided now,
# and the test error, undecided before, now contradicts the paper; and two against TMCL: both
# ARI leads, undecided before, now agree.
_changed = {tuple(i): (r["earlier study"], r["re-run"]) for i, r in changed.iterrows()}
assert _changed == {
    ("ria − cadm", SHARED_NAMES["ari_train"]): ("agrees", "undecided"),
    ("ria − cadm", SHARED_NAMES["pred_error_norm_test"]): ("undecided", "contradicts"),
    ("ria − tmcl", SHARED_NAMES["ari_train"]): ("undecided", "agrees"),
    ("ria − tmcl", SHARED_NAMES["ari_test"]): ("undecided", "agrees"),
}, _changed
# Why the ARI one: CaDM's training-settings ARI was far below ria's in the earlier study and
# is level with it now (within 0.05).
assert old_cadm_ari["ria"] - old_cadm_ari["cadm"] > 0.15, old_cadm_ari
assert abs(cadm_ari["ria"] - cadm_ari["cadm"]) < 0.05, cadm_ari
# Why the error one: the earlier study's raw interval already had CaDM lower (the mean
# difference had the same sign); the balanced data of every setting narrow it.
_d = b_answer.set_index(["baseline", "metric"])["mean_diff"]
_old_err = answer.set_index(["baseline", "metric"]).loc[("cadm", "pred_error_test")]
assert _old_err["mean_diff"] > 0 and _d["cadm", "pred_error_norm_test"] > 0
# Why the TMCL ones: the same sign before; corrected intervals narrower, by about 30% on the
# training settings (where the mean difference also grew) and by over 80% on the test ones.
_old_rows = answer.set_index(["baseline", "metric"])
_new_rows = b_answer.set_index(["baseline", "metric"])
_shrink = {}
for _m in ("ari_train", "ari_test"):
    _o, _n = _old_rows.loc[("tmcl", _m)], _new_rows.loc[("tmcl", _m)]
    assert _o["mean_diff"] > 0 and _n["mean_diff"] > 0, _m
    _shrink[_m] = 1 - corrected_width(_n) / corrected_width(_o)
assert 0.25 < _shrink["ari_train"] < 0.35 and _shrink["ari_test"] > 0.8, _shrink
assert (
    _new_rows.loc[("tmcl", "ari_train"), "mean_diff"]
    > _old_rows.loc[("tmcl", "ari_train"), "mean_diff"]
)

# %% [markdown]
# Four verdicts changed, two against CaDM and two against TMCL.
#
# - The earlier study's lead of `ria` over CaDM on the training-settings ARI is not shown by
#   the re-run. The earlier figure read CaDM at one K-means fit of five settings at the final
#   step, after CaDM's mean ARI had fallen late in training (the learning curves above).
#   Averaged over three curve points, nine settings and 50 restarts, CaDM's mean
#   training-settings ARI is level with `ria`'s, where the earlier study had it far below.
# - The test prediction error, undecided in the earlier study (whose mean difference already
#   had CaDM's error the lower), now reverses the paper's ranking. Measured on every test
#   setting with ten episodes each, CaDM predicts the unseen settings better than `ria`
#   (though not at the final step alone).
# - Against TMCL both ARI leads, undecided in the earlier study, now agree with the paper.
#   Their mean differences had the same sign before, and the re-run's corrected intervals are
#   narrower: by about 30% on the training settings, where the mean difference also grew,
#   and by over 80% on the test settings. Each run's ARI is now the mean of three curve
#   points of 50 restarts on nine training settings and all sixteen test settings. The
#   earlier study had one fit at the final step, of five training settings and one test
#   setting per group.
#
# The other verdicts on these measures are unchanged. The re-run adds those the earlier
# study could not give: the kNN accuracy's leads of `ria` over `no_intervention` and TMCL.
# The earlier study's one other corrected verdict, `ria`'s lower training error than TMCL's,
# has no counterpart: the re-run's measures, fixed before its runs, include no training
# error.
#
# The levels moved too, for the reasons the verdicts did:

# %% tags=["hide-input"]
levels = ari_levels(study, balanced)
display(Markdown(levels_text(levels)))

# %% tags=["remove-cell"]
assert levels["train_old"] > levels["train_new"] and levels["test_old"] > levels["test_new"] + 0.2
_old_tmcl_train = answer.set_index(["baseline", "metric"]).loc[("tmcl", "pred_error_train")]
assert _old_tmcl_train["verdict"] == "agrees", _old_tmcl_train  # "one other corrected verdict"
assert set(cells(answer, "verdict", "agrees")) == {
    ("cadm", "ari_train"),
    ("tmcl", "pred_error_train"),
}
assert "pred_error_train" not in MEASURED and "pred_error_norm_train" not in MEASURED
