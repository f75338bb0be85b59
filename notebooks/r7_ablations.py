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
# # Research record: what each term does, the ablations
#
# If RIA's ordering holds only in part ({doc}`r2_study_results`), which term of the loss does
# what? Each switch is compared seed by seed with the method it changes, on the same five
# measures and estimator:
#
# - the **{term}`future segment`**: the central pair with $M = 1$, stored in
#   `results/study_m1`;
# - the **{term}`relational head`**: the paper's concat head against a symmetric one that can
#   express similarity;
# - the **dist loss** (`ria_no_dist`);
# - the true-label oracle against `ria`.
#
# The paper does not rank these pairs, so each verdict names the better of the two (*first
# better*, *second better*) or none (*undecided*). Like the paper's pairs, they are read
# from Holm-corrected intervals, here over the family of the eight pairs below times the
# five measures (40 comparisons).

# %% tags=["hide-input"]
# %matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
from IPython.display import Markdown, display

from ria_core import MEASURED_NAMES
from ria_core.experiment.record_ablations import (
    ABLATION_PAIRS,
    ablation_changes,
    earlier_ablations,
    plot_context_panels,
    rerun_ablations,
)
from ria_core.experiment.record_earlier import SHARED_NAMES, load_earlier
from ria_core.experiment.record_rerun import load_rerun
from ria_core.experiment.record_text import (
    ablation_sentences,
    cells,
    comparison_row,
    corrected_view,
    mean_of,
    narrow,
    say,
    verdicts_of,
)

RESULTS = Path("..") / "results"
BALANCED, BALANCED_M1 = RESULTS / "study", RESULTS / "study_m1"
rerun = load_rerun(BALANCED)
b_runs, b_answer = rerun.runs, rerun.answer
b_ablations, abl_runs, abl_estimates = rerun_ablations(BALANCED, BALANCED_M1)
study, study_m1 = load_earlier(RESULTS)

# %% [markdown]
# (record-ablations-rerun)=
# ## In the re-run

# %% tags=["hide-input"]
display(corrected_view(b_ablations, MEASURED_NAMES))
display(Markdown(ablation_sentences(b_ablations, MEASURED_NAMES)))

# %% [markdown]
# What the measures mean, seen ({numref}`fig-record-context-panels`): the contexts of the
# nine **training** settings of one seed, projected by PCA, for `ria` and its
# no-intervention ablation, with the paper's future segment ($M = 5$, top) and without it
# ($M = 1$, bottom). Each colour is one setting. The contexts were stored by `ria analyse`
# with each run (`contexts.npz`), so no model is needed here. The ARI in each title is that
# run's stored final-step training-settings ARI.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The contexts of the pendulum's nine training settings, seed 0, projected by PCA: ria (left) and no_intervention (right), with the future segment M = 5 (top) and M = 1 (bottom). One colour per setting; each title gives the run's stored training-settings ARI.", "name": "fig-record-context-panels"}, "image": {"alt": "Four scatter plots in a two-by-two grid, points coloured by setting. Top row, M = 5: the settings form separate clouds, more cleanly for ria. Bottom row, M = 1: the clouds overlap more, most for no_intervention."}}
FIGURE_SEED = 0
fig, panel_ari = plot_context_panels(BALANCED, BALANCED_M1, seed=FIGURE_SEED)
display(fig)
plt.close("all")

# %% [markdown]
# Read the panels with their ARIs (in the titles), since a two-dimensional projection hides
# much. This seed's `ria` ARI at $M = 5$ is above `ria`'s mean over seeds, so the contrast
# is flattering. With $M = 5$, K-means recovers more of `ria`'s settings than of
# `no_intervention`'s. With $M = 1$ the ARI drops for both, and by more for
# `no_intervention`. That is one seed; the table above gives the verdicts over ten.

# %% tags=["remove-cell"]
assert len(panel_ari) == 4, panel_ari
assert panel_ari[("ria", "M = 5")] > panel_ari[("no_intervention", "M = 5")]
assert panel_ari[("ria", "M = 5")] > panel_ari[("ria", "M = 1")]
assert panel_ari[("no_intervention", "M = 5")] > panel_ari[("no_intervention", "M = 1")]
_drop = {m: panel_ari[(m, "M = 5")] - panel_ari[(m, "M = 1")] for m in ("ria", "no_intervention")}
assert FIGURE_SEED == 0 and panel_ari[("ria", "M = 5")] > mean_of(
    b_runs, "ria", "cluster_train_ari"
)
assert _drop["no_intervention"] > _drop["ria"], _drop

# %% tags=["remove-cell"]
assert b_ablations["unpaired_seeds"].map(len).eq(0).all()  # every pair on one dataset
assert len(b_ablations) == 40, len(b_ablations)  # the family: 8 pairs x 5 measures
assert len(ABLATION_PAIRS) == 8
CLUSTERING = ["knn_train", "knn_test", "ari_train", "ari_test"]
# Without the future segment the intervention wins on all four clustering measures; the error
# is not shown.
_m1 = verdicts_of(b_ablations, "ria_m1", "no_intervention_m1")
assert (_m1[CLUSTERING] == "first better").all() and _m1["pred_error_norm_test"] == "undecided"
_m1_gap = comparison_row("ria_m1", "no_intervention_m1", "knn_train", b_ablations)["mean_diff"]
_m5_gap = comparison_row("ria", "no_intervention", "knn_train", b_answer)["mean_diff"]
assert _m1_gap > 3 * _m5_gap, (_m1_gap, _m5_gap)  # "about four times"
# The segment helps both methods' clustering, no_intervention's more (every measure).
_none = verdicts_of(b_ablations, "no_intervention", "no_intervention_m1")
assert (_none[CLUSTERING] == "first better").all()
_ria = verdicts_of(b_ablations, "ria", "ria_m1")
assert (_ria[["knn_train", "knn_test", "ari_train"]] == "first better").all()
for _m in CLUSTERING:
    _gain_none = comparison_row("no_intervention", "no_intervention_m1", _m, b_ablations)
    _gain_ria = comparison_row("ria", "ria_m1", _m, b_ablations)
    assert _gain_none["mean_diff"] > _gain_ria["mean_diff"] > 0, _m
# The head, the dist loss and the oracle: nothing shown but ria_symmetric's test-settings ARI.
_rest = b_ablations[
    b_ablations["method"].isin(
        ["ria_symmetric", "no_intervention_symmetric", "true_label_symmetric", "ria", "true_label"]
    )
    & ~b_ablations["baseline"].isin(["ria_m1"])
]
assert cells(_rest, "verdict", "first better") == {("ria", "ari_test")}, _rest  # ria_symmetric
assert set(_rest.loc[_rest["verdict"] == "first better", "method"]) == {"ria_symmetric"}
assert not (_rest["verdict"] == "second better").any(), _rest
assert len(_rest) == 25, len(_rest)

# %% [markdown]
# **The future segment does most of the clustering, and the intervention matters most
# without it.** Without the segment ($M = 1$), `ria`'s contexts beat `no_intervention`'s on
# all four clustering measures. Its lead in training-settings kNN accuracy is then about
# four times the lead at $M = 5$ ({doc}`r2_study_results`). Adding the segment improves both
# methods' clustering, `no_intervention`'s on every measure and by more than `ria`'s: the
# segment gives the ablation most of what the intervention gives `ria`. Neither verdict
# reaches the test prediction error.
#
# **The symmetric head, the dist loss and the true-label oracle change little that five
# seeds can show.** Of their 25 comparisons, one is decided: the symmetric head's better ARI
# on the test settings. In particular the oracle, told which samples share a setting, does
# not cluster measurably better than `ria`. It learns from the label only through the same
# heads ({doc}`r4_root_causes`, cause 2).

# %% [markdown]
# (record-ablations-earlier)=
# ## In the earlier study
#
# The earlier study's ablations, the same switches (it also stored `ria_symmetric` at
# $M = 1$), read from raw 95% intervals as this book read them before the re-run. They were
# measured the {ref}`legacy way <record-measurement>` ({doc}`r3_earlier_study`):

# %% tags=["hide-input"]
ablations = earlier_ablations(study, study_m1)
display(narrow(ablations[ablations["metric"].isin(["ari_train", "ari_test", "pred_error_test"])]))

# %% [markdown]
# ## What changed
#
# The ablations, pair by pair on the three measures both studies have: the earlier study's
# verdict as this book read it (from the raw 95% interval), the re-run's from its raw
# interval, and the re-run's verdict, from the Holm-corrected one:

# %% tags=["hide-input"]
abl_changes = ablation_changes(ablations, b_ablations)
display(abl_changes)
_abl_changed = abl_changes[abl_changes["earlier study (raw)"] != abl_changes["re-run"]]
_lost = _abl_changed[_abl_changed["re-run"] == "undecided"]
_gained = _abl_changed[_abl_changed["earlier study (raw)"] == "undecided"]
say(
    f"{len(_abl_changed)} of the {len(abl_changes)} ablation verdicts differ from the earlier "
    f"study's: {len(_lost)} decided there and undecided in the re-run, {len(_gained)} "
    "undecided there and decided in the re-run"
)

# %% tags=["remove-cell"]
assert len(abl_changes) == 21, abl_changes  # 7 shared pairs x 3 measures
assert len(_lost) + len(_gained) == len(_abl_changed), _abl_changed  # "no ... is reversed"
_err = SHARED_NAMES["pred_error_norm_test"]
assert abl_changes.loc[("ria − ria_no_dist", _err), "earlier study (raw)"] == "second better"
assert abl_changes.loc[("ria − ria_no_dist", _err), "re-run"] == "undecided"
_oracle = ("true_label_symmetric − true_label", _err)
assert abl_changes.loc[_oracle, "earlier study (raw)"] == "first better"
assert abl_changes.loc[_oracle, "re-run"] == "undecided"
# The findings' "six of its ablation verdicts" read otherwise by the earlier study.
assert len(_abl_changed) == 6, _abl_changed

# %% [markdown]
# No ablation verdict is reversed. The differences are of two kinds (the line under the
# table counts them). Some are verdicts the earlier study called from a raw interval that the
# re-run leaves undecided; the third column says whether the re-run's raw interval or only
# its correction over the family of forty does. The others are verdicts the earlier study
# could not give that the re-run's finer measurement decides. The earlier study's claims
# that the dist loss costs test prediction error, and that the symmetric head lowers the
# oracle's, are among the first kind: the re-run does not show them.
