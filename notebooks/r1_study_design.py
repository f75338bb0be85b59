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
# # Research record: the study's design
#
# This part of the book is the research record, for readers who want the rigour behind the
# findings chapter. It holds every table and check of the study, its earlier version, the
# root causes of the book's first failures, the MuJoCo families, the returns and the
# ablations. Pages R1 to R7 read stored runs under `results/`; none trains a model, and only the
# last section of {doc}`r6_returns` reloads the cached models of chapters 5-7. R8 and R9, the
# engineering of the method and of the planning protocol, reload the book's cached models and
# time them live.
#
# This page says how the study is measured and read, fixed before its runs: the
# **balanced** measurement against the **legacy** one, the estimator, the intervals and
# Holm's correction, where the runs come from, and what each method switches on.

# %% tags=["hide-input"]
from pathlib import Path

from IPython.display import Markdown, display

from ria_core import (
    CONVERGED_CHANGE,
    ESTIMATE_POINTS,
    MEASURED,
    SPREAD_INERTIA,
    Config,
    load_results,
    read_config,
    run_dir_for,
)
from ria_core.experiment.record_design import (
    holm_family,
    interval_calibration,
    measurement_knobs,
    merge_split_ari,
    method_descriptions,
    method_switches,
    provenance_lines,
)
from ria_core.experiment.record_earlier import load_earlier
from ria_core.experiment.record_rerun import load_rerun
from ria_core.experiment.record_text import say

RESULTS = Path("..") / "results"
rerun = load_rerun(RESULTS / "study")
study, study_m1 = load_earlier(RESULTS)

# %% [markdown]
# (record-measurement)=
# ## Balanced and legacy measurement
#
# A run is measured once training ends, and along its learning curve. The library knows two
# ways, `Config.measurement`:
#
# - **legacy**, the protocol of the earlier study's runs: the contexts of two episodes in
#   each of five training settings spread over the list, and one test setting per test
#   group; one K-means fit of 10 restarts at the run's final step; prediction errors on
#   2,000 transitions from the first settings of a split in list order.
# - **balanced**, the re-run's (the `study` preset's): the contexts of held-out episodes
#   (seeds no training run uses) in a grid of nine training settings and in *every* test
#   setting, five episodes each; the kNN accuracy beside K-means with 50 restarts;
#   prediction errors on every setting of each split, the same number of episodes in every
#   setting of a split.
#
# With five settings the legacy ARI takes only a few values. A clustering that merges two
# settings and splits another in half scores about 0.71, whichever settings they are. The
# first lines below compute it for three such clusterings of 40 contexts per setting. So a
# verdict read from it can change with the step it is read at. The study was therefore
# re-run at one commit with the balanced measurement, read by rules written before its runs
# and kept whatever they said. The preset's knobs, from the library:

# %%
merge_split = merge_split_ari()
for (merged, split), ari in merge_split.items():
    print(f"settings {merged} and {merged + 1} merged, setting {split} split in two: ARI {ari:.3f}")
knobs = measurement_knobs()
for knob, value in knobs.items():
    print(f"{knob:50s} {value}")
family = holm_family()
print(f"compared measures: {', '.join(MEASURED)}")
print(f"Holm family: {len(family)} comparisons (the pairs the paper ranks x the measures)")

# %% tags=["remove-cell"]
assert all(round(v, 2) == 0.71 for v in merge_split.values()), merge_split
assert knobs["measurement"] == "balanced" and knobs["torch threads"] == 1
assert knobs["training settings analysed (values per parameter)"] == 3
assert knobs["episodes per analysed setting"] == 5
assert knobs["K-means restarts"] == 50 and knobs["held-out episodes per test setting"] == 10
assert ESTIMATE_POINTS == 3 and CONVERGED_CHANGE == 0.05 and SPREAD_INERTIA == 0.02
assert len(family) == 15 and list(MEASURED)[0] == "knn_train"

# %% [markdown]
# (record-normalised-error)=
# **The normalised test error**, the error the verdicts read, is the one-step squared error
# of the predicted next state, each state dimension divided by the variance of that
# dimension's one-step change in the model's training data, averaged over dimensions. Its
# unit is therefore one training variance of the state change: 1 means a squared error as
# large as that variance. It keeps a fast dimension (a velocity) from outweighing the others.
# The raw error, in the observation's own units, stands beside it in the tables.

# %% [markdown]
# (record-rules)=
# ## How the study is read, fixed before its runs
#
# - **What is measured.** The balanced measurement above. The nine training settings span
#   the training box (pendulum mass and length in {0.75, 1.0, 1.25}; every setting of a
#   one-parameter family). Prediction errors use one held-out episode per pendulum training
#   setting (of 121) and ten per test setting. Each is reported raw and normalised, as a mean,
#   a median and per setting.
# - **The primary measure** is the leave-one-trajectory-out 5-nearest-neighbour accuracy of
#   the setting from $\hat z$ (chapter 7). It moves by one context at a time, so no verdict
#   can ride on a K-means flip. The paper's five K-means scores stand beside it, best of 50
#   restarts, with the ARI's range over solutions within 2% of the best inertia.
# - **One estimator per run:** the mean of a measure over the run's last three learning-curve
#   points (2,400, 2,700 and 3,000 steps). A run counts as converged on a measure when it
#   moved by less than 5% over the last 20% of its steps. The count of converged runs is
#   reported, and the word "flat" is used only of runs that pass.
# - **Verdicts:** for each pair the paper ranks (RIA against no intervention, CaDM and TMCL)
#   and each of the five measures, the paired per-seed difference with its Student-t
#   interval, Holm-corrected over the family of fifteen. The verdict is read from the
#   corrected interval. A verdict that changes when the runs are read at the final step, one
#   curve point earlier, with K-means refitted, or after a rerun with other float rounding
#   (`ria report --robustness`) is called **fragile**, and shown as such.
# - **Provenance:** every run records its commit, whether the tree was clean and a digest of
#   its training data. `ria report` names the commits and flags any pair that did not train
#   on the same data; `ria verify` reruns sampled configs figure by figure.
#
# Two things these rules do not settle. The kNN accuracy was chosen as the primary measure
# after the earlier study had been read (it cannot jump between K-means solutions), so it is
# not blind to that study's results. The K-means scores stand beside it in the same family,
# and where they disagree the record says so. And no rule fixed in advance which verdicts
# would count as "the intervention works". The record reports each verdict, and which hold
# under every reading, and leaves the summing-up to the reader.

# %% [markdown]
# (record-intervals)=
# ### Paired differences with intervals
#
# Runs with the same seed share their data and initial draws, so each pair of methods is
# compared seed by seed. We take the mean of the per-seed differences (first method minus
# second) and its 95% Student-t interval, $\bar d \pm t_{0.975,\,n-1}\, s / \sqrt n$ over the
# $n$ shared seeds. For ARI higher is better, for errors lower. Where the paper ranks the
# pair, the verdict says whether our interval *agrees*, *contradicts* or leaves it
# *undecided* (the interval contains 0). For our own pairs it says which is better. Read an
# "undecided" as "not shown at this many seeds", not as "equal".
#
# Why Student's t and not a bootstrap interval (which the first versions of this book used)?
# With few seeds a percentile bootstrap interval is too narrow. At 3 seeds it is just the
# range of the differences, which excludes 0 whenever all three share a sign: one time in
# four when the two methods are the same. The cell below simulates two identical methods
# (standard-normal per-seed differences) and counts how often each 95% interval calls a
# difference. It should be 5% of the time:

# %%
calibration = interval_calibration()
display(calibration.round(3))

# %% [markdown]
# Student's t stays near 5% at every seed count. The bootstrap calls a difference between
# identical methods far more often, the more so the fewer the seeds: nearly twice as often as
# t at 10 seeds, about five times at 3. So every verdict of the record uses t
# (`paired_comparisons(..., interval="bootstrap")` gives the other).
#
# With fifteen intervals read, one or two may exclude 0 by chance alone. So each verdict is
# read from a Holm-corrected interval (`ria report` prints the raw and the corrected ones; the
# forest figures draw both). Holm's step-down correction widens each of the fifteen
# intervals, the first to the level 1 - 0.05/15 (about 99.7%), later ones a little less, so
# that the chance of any false call among the fifteen stays at 5%. How an interval gets its
# level (`holm_levels`): sort the fifteen t-test p-values. The smallest is tested at
# $0.05 / 15$, the next at $0.05 / 14$, and so on while each is rejected. From the first that
# is not, every later one keeps that step's level. Each comparison's t interval is drawn at
# the level $1 - \alpha_i$ of its step, so it excludes 0 exactly when Holm's test rejects.

# %% tags=["remove-cell"]
# The levels of the re-run's corrected intervals: at most 1 - 0.05/15, none below 95%.
_levels = rerun.answer["level_corrected"]
assert _levels.max() == 1 - 0.05 / 15 and _levels.min() > 0.95, _levels
_ratio = calibration["percentile bootstrap"] / calibration["Student t"]
assert calibration["Student t"].between(0.03, 0.075).all(), calibration
assert calibration["percentile bootstrap"].is_monotonic_decreasing, calibration
assert 1.4 < _ratio[10] < 2.5 and 3.5 < _ratio[3] < 7, _ratio
assert 0.2 < calibration.loc[3, "percentile bootstrap"] < 0.3, calibration  # one in four

# %% [markdown]
# (record-provenance)=
# ## Where the numbers come from
#
# Every stored run is made by `ria sweep` at the study preset (`--scale study`): the paper's
# networks, losses, $\beta$, batch and future segment ($M = 5$), 3,000 gradient steps on
# random-action data, no planner, so no returns. Every run folder holds its `config.json`
# (seed and thread count included), its commit, whether the tree was clean, a digest of its
# training data and its metrics. `ria sweep` skips runs that are already complete, so a
# stopped sweep resumes where it left off. The folders:
#
# - `results/study/`: **the re-run**, made by `bash results/study.sh` from a clean checkout
#   of one commit, read by `ria report results/study`. Beside it, `results/study_m1/` holds
#   the same with one-step targets ($M = 1$). `results/study_t2/` holds `ria` and
#   `no_intervention` at seeds 0-2 of each family made again on two threads, for the
#   float-rounding check. `ria verify results/study --sample N` reruns N stored configs at
#   the current code and compares them figure by figure.
# - `results/earlier/study/` and `results/earlier/study_m1/`: **the earlier study**, measured
#   the legacy way and from many code versions (printed below). Its commands are kept,
#   commented out, in the last part of `results/study.sh`. Rerunning a stored config gives
#   its metrics only at the code that made it, and a run from a tree with uncommitted
#   changes names no such code. That is one reason the re-run replaces it.
#
# {doc}`r6_returns` recomputes the current scale's numbers live from the cached runs of
# chapters 5-7.

# %% tags=["hide-input"]
for line in provenance_lines(RESULTS):
    say(line.strip(), indent="  " if line.startswith("  ") else "")

# %% tags=["remove-cell"]
b_runs = rerun.runs
_mj_prov = load_results(RESULTS / "study").query("env != 'pendulum'")
assert b_runs["commit"].nunique() == 1 and b_runs["clean"].all()
assert set(_mj_prov["commit"]) == set(b_runs["commit"]) and _mj_prov["clean"].all()
assert (b_runs["measurement"] == "balanced").all() and (b_runs["scale"] == "study").all()
for _folder in ("study_m1", "study_t2"):  # the same commit, clean
    _runs = load_results(RESULTS / _folder)
    assert set(_runs["commit"]) == set(b_runs["commit"]) and _runs["clean"].all(), _folder
_seeds = study.groupby(["env", "method"])["seed"].nunique()
assert _seeds["pendulum"].between(5, 10).all(), _seeds["pendulum"]
for _env in set(study["env"]) - {"pendulum"}:
    assert _seeds[_env].between(1, 5).all(), _env  # fewer seeds on MuJoCo
    assert _seeds[_env].size < _seeds["pendulum"].size, _env  # and fewer methods
# Both earlier folders at the study preset, results/earlier/study_m1 with one-step targets.
for _root, _frame in (("study", study), ("study_m1", study_m1)):
    assert (_frame["scale"] == "study").all() and _frame["code_version"].notna().all(), _root
    assert _frame["code_version"].nunique() > 1, _root  # "many code versions"
_m1_cfg = read_config(run_dir_for(RESULTS / "earlier" / "study_m1", "pendulum", "ria", 0))
assert _m1_cfg.future_length == 1 and _m1_cfg.gradient_steps(200) == 3000, _m1_cfg
assert set(study_m1["method"]) == {"ria", "no_intervention"}, set(study_m1["method"])
# Both measurements as this page defines them: the re-run balanced, the earlier study legacy.
assert Config().measurement == "legacy" and Config.for_scale("study").measurement == "balanced"

# %% [markdown]
# (record-methods)=
# ## The methods: one trainer, different switches
#
# Every method is a `MethodSpec` of `ria_core.method.methods`: the same data pipeline,
# networks, optimiser, budget, seeds and planner, with parts of the model and terms of the
# loss switched on or off. That is what makes the comparison fair. ReBAL and GrBAL
# (meta-learning baselines whose numbers the paper copies from CaDM's paper,
# {cite:t}`lee2020context`) are not reimplemented here.

# %% tags=["hide-input"]
display(method_switches())
display(Markdown(method_descriptions()))

# %% [markdown]
# ## References
#
# - {cite:t}`guo2022relational`: Table 1; appendix tables of prediction errors and clustering.
# - {cite:t}`lee2020context` (CaDM).
# - {cite:t}`seo2020trajectory` (TMCL).
