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
# # Results: our numbers beside the paper's
#
# **You will learn**
#
# - whether RIA's contexts cluster by environment better than its ablations and baselines
#   after 3,000 gradient steps (the **study**), with seeds and intervals;
# - how the paper's {cite:p}`guo2022relational` clustering and test prediction error tables
#   compare with what this code measures, and its zero-shot returns (Table 1) at a protocol a
#   CPU affords;
# - how a reading is fixed before the runs and checked after them: which verdicts hold under
#   every other reading, and which are fragile;
# - why the first runs of this book (770 gradient steps, one-step targets) could not show the
#   effect: four root causes;
# - how to produce such tables yourself with one resumable command and `ria report`.
#
# **You need** chapters 5-7 (training, planning, cluster analysis).

# %% tags=["hide-input"]
# %matplotlib inline
import json
import textwrap
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from IPython.display import Markdown, display
from scipy.stats import spearmanr

from ria_core import (
    CONTEXTS,
    CONVERGED_CHANGE,
    ESTIMATE_POINTS,
    MEASURED,
    MEASURED_NAMES,
    METHODS,
    PAIRS,
    RETURN_PAIRS,
    SPREAD_INERTIA,
    Config,
    Pair,
    as_text,
    bootstrap_ci,
    cached_run,
    check,
    context_measures,
    get_family,
    group_errors,
    group_return_comparisons,
    group_returns,
    holm_levels,
    load_contexts,
    load_curves,
    load_estimates,
    load_losses,
    load_results,
    load_robustness,
    load_setting_errors,
    load_setting_returns,
    mean_std_table,
    measured_comparisons,
    measured_table,
    method_colors,
    null_exclusion_rate,
    paired_comparisons,
    paper,
    pick_settings,
    plot_curves,
    plot_embedding,
    plot_forest,
    plot_return_curves,
    prediction_table,
    read_config,
    read_iterations,
    rerun_drift,
    return_comparisons,
    return_group_names,
    returns_table,
    run_dir_for,
    setting_returns_table,
    solutions_enabled,
    study_clustering_table,
    t_interval,
)

STUDY = Path("..") / "results" / "earlier" / "study"
STUDY_M1 = Path("..") / "results" / "earlier" / "study_m1"
study = load_results(STUDY)
study_m1 = load_results(STUDY_M1) if STUDY_M1.exists() else pd.DataFrame()
METRIC_NAMES = {
    "ari_train": "ARI on the training settings",
    "ari_test": "ARI on the test settings",
    "ari_both": "pooled ARI",
    "pred_error_test": "test prediction error",
    "pred_error_train": "train prediction error",
}


def say(text, indent=""):
    """Print ``text`` wrapped to 80 characters (what the book's text column holds), its
    continuation lines indented under the first."""
    print(textwrap.fill(text, width=80, initial_indent=indent, subsequent_indent=indent + "    "))


def narrow(table):
    """A comparisons table as a narrow one to display: indexed by pair and metric (each pair
    named once), the interval in one column, three significant digits. Its verdicts are read
    from the raw 95% interval, and the column says so (the chapter's opening figure reads the
    Holm-corrected ones)."""
    return (
        table.assign(
            pair=table["method"] + " − " + table["baseline"],
            seeds=table["n_seeds"],
            mean=table["mean_diff"].map("{:+.3g}".format),
            interval=[
                f"[{lo:+.3g}, {hi:+.3g}]"
                for lo, hi in zip(table["ci_low"], table["ci_high"], strict=True)
            ],
        )
        .set_index(["pair", "metric"])[["seeds", "mean", "interval", "verdict"]]
        .rename(columns={"interval": "95% interval", "verdict": "verdict (raw interval)"})
    )


def mean_of(frame, method, column):
    """Mean over the pendulum seeds of ``method`` of one column of a results frame."""
    sub = frame[(frame["env"] == "pendulum") & (frame["method"] == method)]
    return float(sub[column].mean())


def comparison(method, baseline, metric, table):
    """The row of ``table`` for one pair and metric."""
    rows = table[
        (table["method"] == method) & (table["baseline"] == baseline) & (table["metric"] == metric)
    ]
    assert len(rows) == 1, (method, baseline, metric)
    return rows.iloc[0]


# %% [markdown]
# ## The answer first
#
# The paper ranks RIA above three other methods on the pendulum: its no-intervention ablation,
# CaDM and TMCL. The study trains each of the four on 10 seeds, all at one commit, and compares
# each pair seed by seed on five measures fixed before its runs (section "How the study is
# read, fixed before its runs"): the accuracy with which a context names its setting (the
# primary measure, a k-nearest-neighbour classifier) and the ARI (adjusted Rand index: 1
# for a clustering that matches the settings exactly, 0 for chance) of K-means, each on the
# training and on the test settings, and the test prediction error. Each row of the figure is
# one comparison: the mean of the per-seed differences (RIA minus the other, a dot), its raw
# 95% Student-t interval (thick bar) and the same interval corrected for reading fifteen
# intervals at once (Holm's step-down correction, thin line with caps; section "Paired
# differences with intervals"). Each interval is coloured by what it says: green, it excludes
# 0 on the side the paper predicts; red, on the other side; grey, it contains 0, which means
# "not shown at this many seeds", not "equal". Higher is better for an accuracy or an ARI,
# lower for an error. The number in parentheses after a pair is its count of shared seeds, and
# accuracies are fractions (a difference of 0.06 is 6 points of accuracy).

# %% tags=["hide-input"]
BALANCED = Path("..") / "results" / "study"
b_runs = load_results(BALANCED)
b_runs = b_runs[b_runs["env"] == "pendulum"]
balanced = load_estimates(BALANCED)
balanced = balanced[balanced["env"] == "pendulum"]
b_pairs = tuple(p for p in PAIRS if p.paper_ranks)
b_answer = measured_comparisons(balanced, b_runs, "pendulum", pairs=b_pairs)
display(
    plot_forest(
        b_answer,
        MEASURED_NAMES,
        raw_label="raw 95% interval",
        corrected_label="Holm-corrected interval",
    )
)
_lead = b_answer.set_index(["baseline", "metric"])["mean_diff"]
_chance = b_runs[["chance_train", "chance_test"]].mean()
display(
    Markdown(
        "**In short**, read by rules fixed before its runs: **the intervention's lead shows on "
        "the primary measure**. `ria`'s contexts name their setting more often than "
        f"`no_intervention`'s, by {100 * _lead['no_intervention', 'knn_train']:.1f} points of "
        "accuracy on the nine training settings and by "
        f"{100 * _lead['no_intervention', 'knn_test']:.1f} on the sixteen unseen test settings "
        f"(chance: {_chance['chance_train']:.0%} and {_chance['chance_test']:.0%}). On the test "
        "settings that lead holds under every other reading; on the training settings it does "
        "not hold at the final step alone. It does not show on the ARI, nor on the test "
        "prediction error. **Against TMCL the paper's ranking holds on all four clustering "
        "measures** (two of them fragile), not on the error. **Against CaDM nothing on the "
        "clustering is shown, and the paper's ranking is reversed on the test prediction "
        "error**: CaDM predicts the unseen settings better than `ria` on the estimator fixed "
        "before the runs, though not at the final step alone."
    )
)

# %% [markdown]
# The same, comparison by comparison, generated from the figure's table (so they cannot
# disagree with it):

# %% tags=["hide-input"]
VERDICT_WORDS = {
    "agrees": "**The paper's ranking holds**, the corrected interval excluding 0 on RIA's side",
    "contradicts": "**The paper's ranking is reversed**, the corrected interval excluding 0 "
    "on the other side",
    "undecided": "**Not shown**, the corrected interval containing 0",
}


def pair_list(rows, table, metric_names):
    """The comparisons of ``rows`` by pair: "`ria` vs `cadm` on pooled ARI, ..."."""
    parts = []
    for (method, baseline), sub in rows.groupby(["method", "baseline"], sort=False):
        total = int(((table["method"] == method) & (table["baseline"] == baseline)).sum())
        names = [f"*{metric_names[m]}*" for m in sub["metric"]]  # names may hold commas
        what = f"all {total} measures" if len(sub) == total > 1 else ", ".join(names)
        parts.append(f"`{method}` vs `{baseline}` on {what}")
    return "; ".join(parts)


def answer_sentences(table, metric_names):
    """One sentence per corrected verdict of ``table``, then one on where the raw intervals
    read differently (``metric_names``: the names of the measures compared)."""
    n = len(table)
    lines = []
    for verdict in ("agrees", "contradicts", "undecided"):
        rows = table[table["verdict"] == verdict]
        where = (
            f"in {len(rows)} of the {n} comparisons: {pair_list(rows, table, metric_names)}"
            if len(rows)
            else f"in none of the {n} comparisons"
        )
        lines.append(f"- {VERDICT_WORDS[verdict]}, {where}.")
    changed = table[table["verdict"] != table["verdict_raw"]]
    if changed.empty:
        lines.append("- Read from the raw 95% intervals, every verdict is the same.")
    else:
        after = " or ".join(f"*{v}*" for v in changed["verdict"].unique())
        lines.append(
            f"- Read from the raw 95% intervals, {len(changed)} of the {n} verdicts "
            + ("differs, " if len(changed) == 1 else "differ, ")
            + ("" if len(changed) == 1 else "each ")
            + f"{after} after the correction; read raw:\n"
            + "\n".join(
                f"  - *{raw}* for {pair_list(sub, table, metric_names)}."
                for raw, sub in changed.groupby("verdict_raw", sort=False)
            )
        )
    return "\n".join(lines)


display(Markdown(answer_sentences(b_answer, MEASURED_NAMES)))
robust = load_robustness(BALANCED, "pendulum")
READINGS = {
    "final": "the final step alone",
    "neighbour": "one curve point earlier",
    "refit": "the final step with K-means refitted",
    "rerun": "the two-thread repeat, with other float rounding",
}
readings = ["estimate", *(c for c in READINGS if c in robust)]
_decided_rows = robust[robust["estimate"] != "undecided"]
_holding = _decided_rows[~_decided_rows["fragile"]]
_fragile_rows = _decided_rows[_decided_rows["fragile"]]


def _where_it_changes(row):
    """The readings under which ``row``'s verdict is not the estimator's (the refit reading
    only for the ARIs: the other measures involve no K-means, so it is the final step's)."""
    shown = [c for c in READINGS if c in row and (c != "refit" or row["metric"].startswith("ari"))]
    changed = [c for c in shown if row[c] != row["estimate"]]
    return "; ".join(
        f"{verdict} under " + " and ".join(READINGS[c] for c in changed if row[c] == verdict)
        for verdict in dict.fromkeys(row[c] for c in changed)
    )


def robustness_sentence(table):
    """Which decided verdicts of a robustness ``table`` hold under every reading, and under
    which readings each of the others changes."""
    decided = table[table["estimate"] != "undecided"]
    unsure = table[(table["estimate"] == "undecided") & table["fragile"]]
    tail = (
        f" Of the undecided, {len(unsure)} would be decided under another reading: "
        + "; ".join(
            f"`{r['method']}` vs `{r['baseline']}` on *{MEASURED_NAMES[r['metric']]}* "
            f"({_where_it_changes(r)})"
            for _, r in unsure.iterrows()
        )
        + "."
        if len(unsure)
        else ""
    )
    if decided.empty:
        return (
            "Read as fixed before the runs (the mean of each run's last three curve points), "
            "no verdict is decided"
            + (
                "." + tail
                if len(unsure)
                else ", and none would be under any of the other readings."
            )
        )
    holding, fragile = decided[~decided["fragile"]], decided[decided["fragile"]]
    text = f"Of the {len(decided)} decided verdicts, **{len(holding)} hold under every other "
    text += 'reading** (section "Does the verdict survive a second look?")'
    text += (": " if len(holding) else "") + "; ".join(
        f"`{r['method']}` vs `{r['baseline']}` on *{MEASURED_NAMES[r['metric']]}*"
        for _, r in holding.iterrows()
    )
    if fragile.empty:
        return text + "." + tail
    return (
        text
        + f". The other {len(fragile)} are **fragile**, each changing under some reading: "
        + "; ".join(
            f"`{r['method']}` vs `{r['baseline']}` on *{MEASURED_NAMES[r['metric']]}* "
            f"({_where_it_changes(r)})"
            for _, r in fragile.iterrows()
        )
        + "."
        + tail
    )


display(Markdown(robustness_sentence(robust)))

# %% tags=["remove-cell"]
# The whole family: three pairs x five measures, 10 shared seeds each, every pair on one
# dataset, each corrected interval containing its raw one.
assert set(b_answer["baseline"]) == {"no_intervention", "cadm", "tmcl"}, b_answer
assert set(b_answer["method"]) == {"ria"} and len(b_answer) == 15, b_answer
assert (b_answer["n_seeds"] == 10).all(), b_answer["n_seeds"]
assert b_answer["unpaired_seeds"].map(len).eq(0).all()
assert (b_answer["ci_low_corrected"] <= b_answer["ci_low"]).all()
assert (b_answer["ci_high_corrected"] >= b_answer["ci_high"]).all()


def _cells(table, column, value):
    """The (baseline, metric) of the rows of ``table`` whose ``column`` is ``value``."""
    rows = table[table[column] == value]
    return set(zip(rows["baseline"], rows["metric"], strict=True))


# The paragraph below: the kNN lead over no_intervention on both splits; over TMCL on all
# four clustering measures; CaDM's test error lower than ria's; nothing else decided.
B_AGREES = {("no_intervention", "knn_train"), ("no_intervention", "knn_test")}
B_AGREES |= {("tmcl", m) for m in ("knn_train", "knn_test", "ari_train", "ari_test")}
assert _cells(b_answer, "verdict", "agrees") == B_AGREES, b_answer
assert _cells(b_answer, "verdict", "contradicts") == {("cadm", "pred_error_norm_test")}
assert (b_answer["verdict"] == b_answer["verdict_raw"]).all()  # "every verdict is the same"
_d = b_answer.set_index(["baseline", "metric"])["mean_diff"]
assert (_d[[("no_intervention", "knn_train"), ("no_intervention", "knn_test")]] > 0).all(), _d
# "on the test settings that lead holds under every other reading; on the training settings
# not at the final step alone": checked with the fragile verdicts below.
assert _d["cadm", "pred_error_norm_test"] > 0  # CaDM's test error lower on average
# What holds on every reading: the test-settings kNN lead over no_intervention and TMCL, and
# the training-settings ARI lead over TMCL; the other four decided verdicts are fragile.
assert _cells(_holding, "estimate", "agrees") == {
    ("no_intervention", "knn_test"),
    ("tmcl", "knn_test"),
    ("tmcl", "ari_train"),
}, _holding
assert _cells(_fragile_rows, "estimate", "agrees") == {
    ("no_intervention", "knn_train"),
    ("tmcl", "knn_train"),
    ("tmcl", "ari_test"),
}, _fragile_rows
assert _cells(_fragile_rows, "estimate", "contradicts") == {("cadm", "pred_error_norm_test")}
assert (_fragile_rows["final"] == "undecided").all()  # each fragile at the final step alone
assert not (robust.loc[robust["estimate"] == "undecided", readings] != "undecided").any().any()
# The re-run holds every pendulum method (10 seeds for the core four, 5 for the rest); the
# MuJoCo families follow.
_b_seeds = b_runs.groupby("method")["seed"].nunique()
# (tmcl_no_adapt differs from tmcl only when planning, which the study does not; ria_backward
# is not one of the study's methods.)
assert set(_b_seeds.index) == set(METHODS) - {"tmcl_no_adapt", "ria_backward"}, _b_seeds
assert (_b_seeds[["ria", "no_intervention", "cadm", "tmcl"]] == 10).all(), _b_seeds
assert (_b_seeds.drop(["ria", "no_intervention", "cadm", "tmcl"]) == 5).all(), _b_seeds
# The MuJoCo part of the re-run, as far as it is stored: the methods and seeds of
# results/study.sh's last two lines (5 seeds of the central three, 3 of the other two).
MUJOCO_PLAN = {"ria": 5, "no_intervention": 5, "cadm": 5, "ria_symmetric": 3, "tmcl": 3}
_mujoco_runs = load_results(BALANCED).query("env != 'pendulum'")
assert set(_mujoco_runs["env"]) <= {"halfcheetah", "cripple_halfcheetah"}, set(_mujoco_runs["env"])
assert set(_mujoco_runs["method"]) <= set(MUJOCO_PLAN), set(_mujoco_runs["method"])
mujoco_seeds = {
    env: _mujoco_runs[_mujoco_runs["env"] == env].groupby("method")["seed"].nunique().to_dict()
    for env in ("halfcheetah", "cripple_halfcheetah")
}
mujoco_complete = all(mujoco_seeds[e] == MUJOCO_PLAN for e in mujoco_seeds)

# %% tags=["hide-input"]
_stored = "; ".join(
    f"{env}: " + ", ".join(f"`{m}` {seeds.get(m, 0)}" for m in MUJOCO_PLAN)
    for env, seeds in mujoco_seeds.items()
)
_planned = ", ".join(f"`{m}` {n}" for m, n in MUJOCO_PLAN.items())
mujoco_planned_runs = sum(MUJOCO_PLAN.values())
mujoco_stored_runs = {env: sum(seeds.values()) for env, seeds in mujoco_seeds.items()}
display(
    Markdown(
        "The re-run holds every pendulum method (the core four at 10 seeds, the ablations, the "
        "oracle and PETS at 5, and beside them the M = 1 pair at 10). For each of the two "
        f"MuJoCo families the last lines of `results/study.sh` plan, in seeds, {_planned} "
        f"({mujoco_planned_runs} runs); "
        + (
            f'all of them are stored ({_stored}), read in section "HalfCheetah and Cripple '
            'HalfCheetah in the re-run".'
            if mujoco_complete
            else f'stored so far: {_stored}. Section "HalfCheetah and Cripple HalfCheetah in '
            'the re-run" reads what is stored; until the rest is, the **earlier study** '
            '(section "The earlier study") is the chapter\'s fuller account of those families, '
            "and says so. That study's measurement was one K-means fit of a few training "
            "settings at each run's final step, its runs came from many commits, and where its "
            "verdicts differ from the re-run's the book's answer is the re-run's (section "
            '"What changed from the earlier study" says which differ, and why).'
        )
    )
)

# %% [markdown]
# The rest of the chapter is the machinery behind this figure: how the study is read and
# where its runs come from, what each method switches on, the re-run's tables and the checks
# behind "fragile", the earlier study with its learning curves, MuJoCo families and
# ablations, why the book's first runs could not show any of it, and the returns.

# %% [markdown]
# ## How the study is read, fixed before its runs
#
# The earlier study (section "The earlier study") was measured on little data: one K-means
# fit of the contexts of two episodes in each of five training settings and one setting per
# test group, prediction errors on the first settings of a split, and runs from many
# commits. With five settings its ARI takes only a few values: a clustering that merges two
# settings and splits another in half scores about 0.71, whichever settings they are (the
# first lines below compute it for three such clusterings of 40 contexts per setting), so a
# verdict read from it can change with the step it is read at. So the study was re-run, at
# one commit, with a measurement fixed in the library before the runs (`Config.measurement =
# "balanced"`, the study preset's), and read by the rules below, written before its runs and
# kept whatever they said. The preset's knobs, from the library:

# %%
import numpy as np
from sklearn.metrics import adjusted_rand_score

true_setting = np.repeat(np.arange(5), 40)  # five settings, 40 contexts each
merge_split_ari = {}
for merged, split in ((0, 4), (2, 0), (1, 4)):
    clusters = true_setting.copy()
    clusters[true_setting == merged + 1] = merged  # two settings in one cluster...
    clusters[(true_setting == split) & (np.arange(200) % 2 == 0)] = merged + 1  # ...one in two
    merge_split_ari[(merged, split)] = adjusted_rand_score(true_setting, clusters)
    print(
        f"settings {merged} and {merged + 1} merged, setting {split} split in two: "
        f"ARI {merge_split_ari[(merged, split)]:.3f}"
    )

measure_cfg = Config.for_scale("study")
measure_knobs = {
    "measurement": measure_cfg.measurement,
    "training settings analysed (values per parameter)": measure_cfg.analysis_grid,
    "episodes per analysed setting": measure_cfg.analysis_episodes,
    "contexts per episode": measure_cfg.analysis_contexts,
    "K-means restarts": measure_cfg.kmeans_restarts,
    "held-out episodes per training setting": measure_cfg.heldout_train_episodes,
    "held-out episodes per test setting": measure_cfg.heldout_test_episodes,
    "torch threads": measure_cfg.threads,
}
for knob, value in measure_knobs.items():
    print(f"{knob:50s} {value}")
family = [(p.method, p.baseline, m) for p in PAIRS if p.paper_ranks for m in MEASURED]
print(f"compared measures: {', '.join(MEASURED)}")
print(f"Holm family: {len(family)} comparisons (the pairs the paper ranks x the measures)")

# %% tags=["remove-cell"]
assert all(round(v, 2) == 0.71 for v in merge_split_ari.values()), merge_split_ari
assert measure_cfg.measurement == "balanced" and measure_cfg.threads == 1
assert measure_cfg.analysis_grid == 3 and measure_cfg.analysis_episodes == 5
assert measure_cfg.kmeans_restarts == 50 and measure_cfg.heldout_test_episodes == 10
assert ESTIMATE_POINTS == 3 and CONVERGED_CHANGE == 0.05 and SPREAD_INERTIA == 0.02
assert len(family) == 15 and list(MEASURED)[0] == "knn_train"

# %% [markdown]
# - **What is measured.** Contexts of held-out episodes (seeds no training run uses), five per
#   setting, in a grid of nine training settings that spans the training box (mass and length
#   in {0.75, 1.0, 1.25}; every setting of a one-parameter family) and in *every* test setting;
#   prediction errors on every setting of each split, the same number of episodes in every
#   setting of a split (one per pendulum training setting, of 121; ten per test setting, as the
#   paper evaluates), raw and in the model's normalised space, mean, median and per setting.
# - **The primary measure** is the leave-one-trajectory-out 5-nearest-neighbour accuracy of the
#   setting from $\hat z$ (chapter 7): it moves by one context at a time, so no verdict can
#   ride on a K-means flip. The paper's five K-means scores stand beside it, best of 50
#   restarts, with the ARI's range over solutions within 2% of the best inertia.
# - **One estimator per run:** the mean of a measure over the run's last three learning-curve
#   points (2,400, 2,700 and 3,000 steps). A run counts as converged on a measure when it moved
#   by less than 5% over the last 20% of its steps; the count of converged runs is reported, and
#   the word "flat" is used only of runs that pass.
# - **Verdicts:** for each pair the paper ranks (RIA against no intervention, CaDM and TMCL) and
#   each of the five measures above, the paired per-seed difference with its Student-t interval,
#   Holm-corrected over the family of fifteen; the verdict is read from the corrected interval.
#   A verdict that changes when the runs are read at the final step, one curve point earlier,
#   with K-means refitted, or after a rerun with other float rounding (`ria report
#   --robustness`) is called fragile here, and shown as such.
# - **Provenance:** every run records its commit, whether the tree was clean and a digest of its
#   training data; `ria report` names the commits and flags any pair that did not train on the
#   same data, and `ria verify` reruns sampled configs figure by figure.
#
# Two things these rules do not settle, said here so that a reader can weigh them. The kNN
# accuracy was chosen as the primary measure after the earlier study had been read (on the
# grounds above: it cannot jump between K-means solutions), so it is not blind to that
# study's results; the K-means scores stand beside it in the same family, and where they
# disagree the chapter says so. And no rule fixed in advance which verdicts would count as
# "the intervention works": the chapter reports each verdict and which of them hold under
# every reading, and leaves the summing-up to the reader.

# %% [markdown]
# ### Paired differences with intervals
#
# Runs with the same seed share their data and initial draws, so each pair of methods is
# compared seed by seed: the mean of the per-seed differences (first method minus second)
# and its 95% Student-t interval, $\bar d \pm t_{0.975,\,n-1}\, s / \sqrt n$ over the $n$
# shared seeds. For ARI higher is better, for errors lower. Where the paper ranks the pair
# (RIA above its no-intervention ablation, CaDM and TMCL), the verdict says whether our
# interval *agrees*, *contradicts* or leaves it *undecided* (the interval contains 0); for our
# own pairs it says which is better. Read an "undecided" as "not shown at this many seeds",
# not as "equal".
#
# Why Student's t and not a bootstrap interval (which the first versions of this chapter
# used): with few seeds a percentile bootstrap interval is too narrow. At 3 seeds it is just
# the range of the differences, which excludes 0 whenever all three share a sign: one time in
# four when the two methods are the same. The cell below simulates two identical methods
# (standard-normal per-seed differences) and counts how often each 95% interval calls a
# difference, which should be 5% of the time:

# %%
calibration = pd.DataFrame(
    {
        n: {
            "Student t": null_exclusion_rate(t_interval, n, trials=2000),
            "percentile bootstrap": null_exclusion_rate(
                lambda d: bootstrap_ci(d, n_resamples=2000), n, trials=2000
            ),
        }
        for n in (3, 5, 10)
    }
).T.rename_axis("seeds")
display(calibration.round(3))

# %% [markdown]
# Student's t stays near 5% at every seed count; the bootstrap calls a difference between
# identical methods far more often, the more so the fewer the seeds: nearly twice as often
# as t at 10 seeds, about five times at 3. So every verdict of this chapter uses t
# (`paired_comparisons(..., interval="bootstrap")` gives the other). With some fifteen
# intervals read, one or two may exclude 0 by chance alone, so each verdict is read from a
# Holm-corrected interval (`ria report` prints the raw and the corrected ones; the forest
# figures draw both): Holm's step-down correction widens each of the fifteen intervals of the
# pairs the paper ranks (the first to the level 1 - 0.05/15, about 99.7%, later ones a
# little lower), so that the chance of any false call among the fifteen stays at 5%. How an
# interval gets its level (`holm_levels`): sort the fifteen t-test p-values; the smallest is
# tested at $0.05 / 15$, the next at $0.05 / 14$, and so on while each is rejected; from the
# first that is not, every later one keeps that step's level. Each comparison's t interval is
# then drawn at the level $1 - \alpha_i$ of its step, so it excludes 0 exactly when Holm's
# test rejects.

# %% tags=["remove-cell"]
# The levels of the re-run's corrected intervals: at most 1 - 0.05/15, none below 95%.
assert (
    b_answer["level_corrected"].max() == 1 - 0.05 / 15 and b_answer["level_corrected"].min() > 0.95
)
_ratio = calibration["percentile bootstrap"] / calibration["Student t"]
assert calibration["Student t"].between(0.03, 0.075).all(), calibration
assert calibration["percentile bootstrap"].is_monotonic_decreasing, calibration
assert 1.4 < _ratio[10] < 2.5 and 3.5 < _ratio[3] < 7, _ratio
assert 0.2 < calibration.loc[3, "percentile bootstrap"] < 0.3, calibration  # one in four

# %% [markdown]
# ## Where the numbers come from
#
# Every stored run is made by `ria sweep` at the study preset (`--scale study`): the paper's
# networks, losses, $\beta$, batch and future segment ($M = 5$), 3,000 gradient steps on
# random-action data, no planner, so no returns. Every run folder holds its `config.json`
# (seed and thread count included), its commit, whether the tree was clean, a digest of its
# training data and its metrics. `ria sweep` skips runs that are already complete, so a
# stopped sweep resumes where it left off. The folders:
#
# - `results/study/`: **the re-run**, made by `bash results/study.sh` from a clean
#   checkout of one commit and read by `ria report results/study`; beside it
#   `results/study_m1/` (the same with one-step targets, $M = 1$) and
#   `results/study_t2/` (`ria` and `no_intervention` at seeds 0-2 of each family made
#   again on two threads, for the float-rounding check). `ria verify results/study
#   --sample N` reruns N stored configs at the current code and compares them figure by
#   figure.
# - `results/earlier/study/` and `results/earlier/study_m1/`: **the earlier study**, made by
#   the commands kept, commented out, in the last part of `results/study.sh`, measured the
#   legacy way and from many code versions (printed below). Rerunning a stored config gives
#   its metrics only at the code that made it, and a run from a tree with uncommitted changes
#   names no such code: that is one reason the re-run replaces it.
#
# The last section recomputes the current scale's numbers live from the cached runs of
# chapters 5-7.

# %% tags=["hide-input"]
print(
    f"{BALANCED}, pendulum: {len(b_runs)} runs: "
    + ", ".join(f"{m} x{n}" for m, n in b_runs.groupby("method")["seed"].nunique().items())
)
say(
    f"commits: {', '.join(c[:10] for c in sorted(b_runs['commit'].unique()))}; "
    f"clean tree: {bool(b_runs['clean'].all())}; measurement: "
    f"{', '.join(sorted(b_runs['measurement'].unique()))}; training time "
    f"{b_runs['train_seconds'].sum() / 3600:.1f} hours",
    indent="  ",
)
_mj_prov = load_results(BALANCED).query("env != 'pendulum'")
say(
    f"{BALANCED}, HalfCheetah and Cripple HalfCheetah: {len(_mj_prov)} runs; commits: "
    f"{', '.join(c[:10] for c in sorted(_mj_prov['commit'].unique()))}; clean tree: "
    f"{bool(_mj_prov['clean'].all())}",
    indent="  ",
)
for _folder in ("study_m1", "study_t2"):
    _runs = load_results(Path("..") / "results" / _folder)
    say(
        f"results/{_folder}: {len(_runs)} runs ("
        + "; ".join(
            f"{env}: "
            + ", ".join(f"{m} x{n}" for m, n in sub.groupby("method")["seed"].nunique().items())
            for env, sub in _runs.groupby("env")
        )
        + f"); commits: {', '.join(c[:10] for c in sorted(_runs['commit'].unique()))}; clean "
        f"tree: {bool(_runs['clean'].all())}",
        indent="  ",
    )
print(f"earlier study: {len(study)} runs in {STUDY}, {len(study_m1)} in {STUDY_M1}")
for root, frame in ((STUDY, study), (STUDY_M1, study_m1)):
    versions = frame["code_version"]
    say(
        f"{root}: preset {', '.join(sorted(frame['scale'].unique()))}; "
        f"{versions.nunique()} code versions, {int(versions.str.endswith('+dirty').sum())} of the "
        f"{len(frame)} runs from a tree with uncommitted changes",
        indent="  ",
    )
for env, runs in study.groupby("env"):
    counts = runs.groupby("method")["seed"].count()
    say(f"{env}: " + ", ".join(f"{m} x{n}" for m, n in counts.items()), indent="  ")

# %% tags=["remove-cell"]
assert b_runs["commit"].nunique() == 1 and b_runs["clean"].all()
assert set(_mj_prov["commit"]) == set(b_runs["commit"]) and _mj_prov["clean"].all()
assert (b_runs["measurement"] == "balanced").all() and (b_runs["scale"] == "study").all()
for _folder in ("study_m1", "study_t2"):  # the same commit, clean
    _runs = load_results(Path("..") / "results" / _folder)
    assert set(_runs["commit"]) == set(b_runs["commit"]) and _runs["clean"].all(), _folder
_seeds = study.groupby(["env", "method"])["seed"].nunique()
assert _seeds["pendulum"].between(5, 10).all(), _seeds["pendulum"]
for _env in set(study["env"]) - {"pendulum"}:
    assert _seeds[_env].between(1, 5).all(), _env  # fewer seeds on MuJoCo
    assert _seeds[_env].size < _seeds["pendulum"].size, _env  # and fewer methods
# Both earlier folders at the study preset, results/study_m1 with one-step targets (M = 1).
for _root, _frame in ((STUDY, study), (STUDY_M1, study_m1)):
    assert (_frame["scale"] == "study").all() and _frame["code_version"].notna().all(), _root
    assert _frame["code_version"].nunique() > 1, _root  # "many code versions"
_m1_cfg = read_config(run_dir_for(STUDY_M1, "pendulum", "ria", 0))
assert _m1_cfg.future_length == 1 and _m1_cfg.gradient_steps(200) == 3000, _m1_cfg
assert set(study_m1["method"]) == {"ria", "no_intervention"}, set(study_m1["method"])

# %% [markdown]
# ## The methods: one trainer, different switches
#
# Every method below is a `MethodSpec` of `ria_core.method.methods`: the same data pipeline,
# networks, optimiser, budget, seeds and planner, with parts of the model and terms of the loss
# switched on or off. That is what makes the comparison fair. ReBAL and GrBAL (meta-learning
# baselines whose numbers the paper copies from CaDM's paper, {cite:t}`lee2020context`) are not
# reimplemented here.

# %% tags=["hide-input"]
switches = pd.DataFrame(
    [
        {
            "method": m.name,
            "context z": m.uses_context,
            "relation loss": m.relation,
            "dist loss": m.dist,
            "backward model": m.backward,
            "heads": m.n_heads,
        }
        for m in METHODS.values()
    ]
).set_index("method")
display(switches)
display(Markdown("\n".join(f"- `{m.name}`: {m.description}." for m in METHODS.values())))

# %% [markdown]
# ## The re-run: the pendulum at one commit
#
# The re-run's runs so far: the pendulum's `ria`, `no_intervention`, CaDM and TMCL, 10 seeds
# each, read by the rules fixed above. Each cell is the mean ± std over seeds of the run
# estimates (the mean over the last three curve points):

# %% tags=["hide-input"]
b_table = measured_table(balanced, "pendulum")
display(b_table)
CONVERGED = {m: f"converged_{column}" for m, (column, _) in MEASURED.items()}
converged = {m: int(balanced[c].sum()) for m, c in CONVERGED.items()}
say(
    f"converged (moved by less than {CONVERGED_CHANGE:.0%} over the last 20% of the steps), "
    f"of {len(balanced)} runs: "
    + ", ".join(f"{MEASURED_NAMES[m]} {n}" for m, n in converged.items())
)
_b = b_answer.set_index(["baseline", "metric"])["verdict"]

# %% [markdown]
# Two things the rules promise beside the table, at each run's final step: how far the ARI
# moves between K-means solutions within 2% of the best inertia (the range over those
# near-ties, mean over seeds), and the median of the normalised test error beside its mean
# (the mean is dominated by a few far settings, below):

# %% tags=["hide-input"]
beside = (
    b_runs.groupby("method")[
        [
            "cluster_train_ari_min",
            "cluster_train_ari_max",
            "pred_normalised_test_mean",
            "pred_normalised_test_median",
        ]
    ]
    .mean()
    .reindex([m for m in METHODS if m in set(b_runs["method"])])
    .rename(
        columns={
            "cluster_train_ari_min": "ARI train, near-tie min",
            "cluster_train_ari_max": "ARI train, near-tie max",
            "pred_normalised_test_mean": "test error (norm.), mean",
            "pred_normalised_test_median": "test error (norm.), median",
        }
    )
)
display(beside.map("{:.3g}".format))

# %% tags=["remove-cell"]
# "dominated by a few far settings": the mean is many times the median for every method.
assert (beside["test error (norm.), mean"] > 20 * beside["test error (norm.), median"]).all()
_ctx = beside["ARI train, near-tie min"].notna()
assert (
    beside.loc[_ctx, "ARI train, near-tie max"] >= beside.loc[_ctx, "ARI train, near-tie min"]
).all()

# %% tags=["remove-cell"]
# "Not every run has converged": the word "flat" is not used of these runs.
assert min(converged.values()) < len(balanced), converged
# "TMCL clusters least": the lowest mean on every clustering measure.
_means = balanced.groupby("method")[["knn_train", "knn_test", "ari_train", "ari_test"]].mean()
assert (_means.idxmin() == "tmcl").all(), _means

# %% [markdown]
# Not every run has converged on every measure by the criterion fixed above (the counts
# printed), so none of them is called flat here. Their learning curves, one line per method
# (the mean over seeds, the band from the lowest to the highest seed): the ARI of the nine
# training settings (left) and the raw test error (right), against gradient steps; each
# run's estimate is the mean of its last three points.

# %% tags=["hide-input"]
_fig = plot_curves(BALANCED, "pendulum")
_fig.suptitle("the re-run (results/study), " + _fig.get_suptitle())
display(_fig)
plt.close("all")

# %% [markdown]
# TMCL clusters least on every clustering measure (the table above), which is where its four
# verdicts at the top come from.
#
# **Where CaDM's lower test error comes from.** Per test setting, the normalised one-step
# error (the mean over the ten seeds of each method): CaDM's is the lowest of the four core
# methods' in most settings, the two that dominate the mean (length 0.2, far below the
# training range) included. But those two also supply most of the gap between `ria`'s mean
# and CaDM's (the line under the table), so the verdict on the mean rests mostly on them,
# while CaDM's lead in the other settings is smaller and broad:
#
# %% tags=["hide-input"]
setting_errors = load_setting_errors(BALANCED)
setting_errors = setting_errors[
    (setting_errors["env"] == "pendulum") & (setting_errors["split"] == "test")
]
per_setting = setting_errors.pivot_table(
    index="setting", columns="method", values="normalised", aggfunc="mean"
)
test_settings = get_family("pendulum").settings("test")
per_setting.index = [
    f"mass {test_settings[i]['mass']:g}, length {test_settings[i]['length']:g}"
    for i in per_setting.index
]
cadm_lower = int((per_setting["cadm"] < per_setting["ria"]).sum())
display(per_setting[["ria", "no_intervention", "cadm", "tmcl"]].map("{:.3g}".format))
_gap = per_setting["ria"] - per_setting["cadm"]
_extreme = per_setting["ria"].nlargest(2).index  # the two settings that dominate the mean
extreme_share = float(_gap[_extreme].sum() / _gap.sum())
say(
    f"CaDM's error is below ria's in {cadm_lower} of the {len(per_setting)} test settings; "
    f"the median ratio CaDM / ria is {(per_setting['cadm'] / per_setting['ria']).median():.2f}; "
    f"the two settings with ria's largest errors ({', '.join(_extreme)}) make "
    f"{extreme_share:.0%} of the summed gap ria - CaDM"
)

# %% tags=["remove-cell"]
assert cadm_lower >= 12 and len(per_setting) == 16, (cadm_lower, len(per_setting))
_lowest = per_setting[["ria", "no_intervention", "cadm", "tmcl"]].idxmin(axis=1)
assert (_lowest == "cadm").sum() > len(per_setting) / 2, _lowest.value_counts()
assert (per_setting.loc[_extreme, "cadm"] < per_setting.loc[_extreme, "ria"]).all()
assert all("length 0.2" in name for name in _extreme), _extreme
assert extreme_share > 0.75, extreme_share  # "most of the gap"
assert (per_setting["cadm"] / per_setting["ria"]).median() < 1  # "smaller and broad"

# %% [markdown]
# ### Does the verdict survive a second look?
#
# The same comparisons read at the final step alone (column `final`), one curve point
# earlier (`neighbour`), with K-means refitted from other random starts (`refit`), and with
# six runs made again with other float rounding (`rerun`, the two-thread repeat), beside the
# estimator fixed before the runs (`estimate`, the mean of the last three curve points).
# `ria report results/study --robustness --rerun results/study_t2` makes the
# table and stores it in `pendulum/robustness.json`. The two-thread repeat is `ria` and
# `no_intervention`, seeds 0-2, trained on two threads instead of one (`--threads 2`): the
# same data, summed in another order, as another CPU would sum it; its reading puts those six
# runs in place of their originals:

# %% tags=["hide-input"]
display(
    robust.assign(measure=robust["metric"].map(MEASURED_NAMES)).set_index(
        ["method", "baseline", "measure"]
    )[readings + ["fragile"]]
)
fragile = robust[robust["fragile"]]
display(
    Markdown(
        f"{len(fragile)} of the {len(robust)} verdicts change under another reading"
        + (
            ": "
            + "; ".join(
                f"`{r['method']}` vs `{r['baseline']}` on {MEASURED_NAMES[r['metric']]} "
                + "("
                + ", ".join(f"{c}: *{r[c]}*" for c in readings)
                + ")"
                for _, r in fragile.iterrows()
            )
            + "."
            if len(fragile)
            else "."
        )
    )
)

# %% tags=["remove-cell"]
assert robust.attrs["rerun_folder"] == "study_t2" and "rerun" in robust
_r = robust.set_index(["baseline", "metric"])
# "fragile", the four of them in the same way: each holds on the study's estimator and one
# point earlier, not at the final step alone.
FRAGILE = {("no_intervention", "knn_train"), ("tmcl", "knn_train"), ("tmcl", "ari_test")}
FRAGILE |= {("cadm", "pred_error_norm_test")}
assert _cells(fragile, "fragile", True) == FRAGILE, fragile
assert (fragile["final"] == "undecided").all() and (
    fragile["neighbour"] == fragile["estimate"]
).all()
# "the refit reading is the final step's": its kNN accuracy is the final reading's, unrefitted
_knn = robust[robust["metric"].str.startswith("knn")]
assert (_knn["refit"] == _knn["final"]).all(), _knn
# The rerun reading changes one verdict: the lead over TMCL on the training-settings kNN.
assert _cells(robust, "rerun", "undecided") - _cells(robust, "estimate", "undecided") == {
    ("tmcl", "knn_train")
}
assert (robust["rerun"] != robust["estimate"]).sum() == 1
_holds = {("no_intervention", "knn_test"), ("tmcl", "knn_test"), ("tmcl", "ari_train")}
for _cell in _holds:
    assert (_r.loc[_cell, readings] == "agrees").all(), _cell

# %% [markdown]
# So four of the seven decided verdicts are **fragile**, all in the same way: each holds on
# the mean of the last three curve points, the estimator fixed before the runs, and one point
# earlier, but not at the final step alone, whose interval reaches 0. (The refit reading is
# the final step with the ARIs' K-means refitted; the kNN accuracy involves no K-means, so
# under it the kNN verdicts are the final step's.) One of the four, the lead over TMCL on the
# training-settings kNN accuracy, also fails the rerun reading, which puts three reruns of
# `ria` in place of their originals against TMCL's unchanged runs. The kNN accuracy's lead of
# `ria` on the test settings, the settings no run trained on, over `no_intervention` and over
# TMCL, and its lead over TMCL on the training-settings ARI hold on every reading.
#
# **What another machine gives.** How far the six reruns moved from their originals, per
# measure (`rerun_drift`), beside the spread of the same measure between the ten seeds of a
# method (the standard deviation, averaged over the two methods):

# %% tags=["hide-input"]
RERUN = Path("..") / "results" / "study_t2"
drift = rerun_drift(BALANCED, RERUN)
drift = drift[drift["env"] == "pendulum"]
_rerun_runs = load_results(RERUN)


def drift_against_spread(drift, estimates):
    """Per measure (rows, named), the median and largest |drift| of the reruns in ``drift``
    (``rerun_drift``), the spread between seeds of the rerun methods in ``estimates`` (their
    stds, ddof=1, averaged) and the median's ratio to it."""
    central = estimates[estimates["method"].isin(set(drift["method"]))]
    table = pd.DataFrame(
        {
            MEASURED_NAMES[m]: {
                "median |drift|": drift.loc[drift["metric"] == m, "drift"].abs().median(),
                "largest |drift|": drift.loc[drift["metric"] == m, "drift"].abs().max(),
                "seed-to-seed std": central.groupby("method")[column].std(ddof=1).mean(),
            }
            for m, (column, _) in MEASURED.items()
        }
    ).T
    table["median / std"] = table["median |drift|"] / table["seed-to-seed std"]
    return table


drift_table = drift_against_spread(drift, balanced)


def _threads(folder, run):
    """The thread count a run's config.json records."""
    return read_config(run_dir_for(folder, run["env"], run["method"], run["seed"])).threads


_pairs = _rerun_runs.merge(b_runs, on=["env", "method", "seed"], suffixes=("_rerun", ""))
_pairs["threads_rerun"] = [_threads(RERUN, r) for _, r in _pairs.iterrows()]
_pairs["threads"] = [_threads(BALANCED, r) for _, r in _pairs.iterrows()]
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
# Every measure of every rerun moved: a run is bit for bit the same only at the thread count
# and on the kind of CPU that made it (`ria verify` checks that), not on another. On the
# clustering measures a rerun's typical move is comparable to the spread between seeds (from
# about half of it to about once, the last column); on the test error it is a small part of
# it. So a reader who reruns a stored config on another machine should expect each run's
# clustering numbers to differ as if it were another seed. What may carry over are the
# verdicts that do not hang on a few runs: with six reruns in place of their originals (a
# third of the central pair's runs), one verdict of the fifteen changed (the `rerun` column
# above), one already fragile at the final step. A full rerun on another machine, which this
# check does not make, could move the other fragile ones too; the three verdicts that hold
# on every reading are the ones to expect.

# %% [markdown]
# ### Why `ria`'s ARI is not the paper's 0.937
#
# The paper reports an ARI of 0.937 for RIA on the pendulum without saying which settings it
# clustered; the re-run's `ria` scores about 0.56 on its nine training settings (the
# estimator; about 0.58 at the final step, whose contexts are the ones stored and re-scored
# below). Three things
# differ that can be measured here: **which settings** are clustered, **how many steps** the
# model trained, and **what data** the contexts come from. The first, from the stored
# contexts of each `ria` run at its final step (`contexts.npz`: five held-out random-action
# episodes per setting, ten contexts each), re-scored on smaller sets of the nine training
# settings by the study's own measure (`context_measures`: K-means best of 50 restarts, with
# the study's K-means seed, and the kNN accuracy); the first row re-scores all nine and must
# give each run's stored final-step ARI:

# %% tags=["hide-input"]
SETTING_SETS = {
    "all nine (the study's)": lambda mass, length: np.ones_like(mass, dtype=bool),
    "three masses at length 1": lambda mass, length: length == 1,
    "three lengths at mass 1": lambda mass, length: mass == 1,
    "the four corners": lambda mass, length: (mass != 1) & (length != 1),
    "the diagonal: (0.75, 0.75), (1, 1), (1.25, 1.25)": lambda mass, length: mass == length,
    "two opposite corners: (0.75, 0.75), (1.25, 1.25)": lambda mass, length: (
        (mass == length) & (mass != 1)
    ),
}
_set_rows = []
for _seed in sorted(balanced.loc[balanced["method"] == "ria", "seed"].astype(int)):
    _dir = run_dir_for(BALANCED, "pendulum", "ria", _seed)
    _c = load_contexts(_dir / CONTEXTS)
    _train = _c.subset(~_c.is_test)
    _mass, _length = _train.setting_values("mass"), _train.setting_values("length")
    for _name, _pick in SETTING_SETS.items():
        _sub = _train.subset(_pick(_mass, _length))
        # seed 0: the K-means seed of the study's analysis (`analyse_run`), so row one
        # reproduces the stored scores
        _scores = context_measures(_sub.Z, _sub.labels, _sub.traj_ids, restarts=50, seed=0)
        _set_rows.append(
            {
                "settings": _name,
                "seed": _seed,
                "n": len(_sub.names),
                "ari": _scores["ari"],
                "knn": _scores["knn_accuracy"],
            }
        )
setting_sets = pd.DataFrame(_set_rows)
set_table = (
    setting_sets.groupby("settings", sort=False)
    .agg(
        settings_n=("n", "first"), ari=("ari", "mean"), ari_std=("ari", "std"), knn=("knn", "mean")
    )
    .rename(
        columns={
            "settings_n": "settings clustered",
            "ari": "ARI (mean over seeds)",
            "ari_std": "ARI std",
            "knn": "kNN accuracy",
        }
    )
)
display(set_table.round(3))
_ria_curve = (
    load_curves(BALANCED)
    .query("env == 'pendulum' and method == 'ria'")
    .groupby("steps")["ari_train"]
    .mean()
)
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
# smaller set of the nine, and on three settings along the diagonal or two opposite corners
# they reach the paper's 0.937 (the table): what pulls the study's ARI down is that its nine
# settings are neighbours, 0.25 apart in mass and in length, and K-means must cut between
# every pair of them; the kNN accuracy, which only asks whether a context's nearest
# neighbours share its setting, is above 0.95 on every smaller set. So our 0.58 and the
# paper's 0.937 measure different tasks until the paper's settings are known; the paper's
# t-SNE figure suggests settings farther apart (masses 0.5 and 1.3 among them). **How many
# steps** accounts for some of the rest: `ria`'s mean ARI on the nine settings was still
# rising over the last 1,200 of its 3,000 steps (the line under the table), against the
# paper's far longer training (chapter 5). **What data** cannot be measured here: the paper
# does not say which episodes its contexts were encoded from; ours are held-out
# random-action episodes.

# %% [markdown]
# ### What each term does: the ablations in the re-run
#
# If RIA's ordering holds only in part, which term of the loss does what? Each switch is
# compared seed by seed with the method it changes, on the same five measures and estimator:
# the **{term}`future segment`** (the central pair with $M = 1$, stored in
# `results/study_m1`), the **{term}`relational head`** (the paper's concat head
# against a symmetric one that can express similarity), the **dist loss** (`ria_no_dist`), and
# the true-label oracle against `ria`. These pairs are not ranked by the paper, so each
# verdict names the better of the two (*first better*, *second better*) or none
# (*undecided*), read, like the paper's pairs, from Holm-corrected intervals, here over the
# family of the eight pairs below times the five measures (40 comparisons).

# %% tags=["hide-input"]
BALANCED_M1 = Path("..") / "results" / "study_m1"
_m1_runs = load_results(BALANCED_M1).query("env == 'pendulum'")
_m1_estimates = load_estimates(BALANCED_M1).query("env == 'pendulum'")
abl_runs = pd.concat(
    [b_runs, _m1_runs.assign(method=_m1_runs["method"] + "_m1")], ignore_index=True
)
abl_estimates = pd.concat(
    [balanced, _m1_estimates.assign(method=_m1_estimates["method"] + "_m1")], ignore_index=True
)
ABLATION_PAIRS = (
    Pair("ria_m1", "no_intervention_m1", False),
    Pair("ria", "ria_m1", False),
    Pair("no_intervention", "no_intervention_m1", False),
    Pair("ria_symmetric", "ria", False),
    Pair("no_intervention_symmetric", "no_intervention", False),
    Pair("true_label_symmetric", "true_label", False),
    Pair("ria", "ria_no_dist", False),
    Pair("true_label", "ria", False),
)
b_ablations = measured_comparisons(abl_estimates, abl_runs, "pendulum", pairs=ABLATION_PAIRS)


def corrected_view(table, names):
    """A comparisons table to read: per pair and measure the seeds, the mean difference, the
    Holm-corrected interval and the verdict read from it."""
    return (
        table.assign(
            pair=table["method"] + " − " + table["baseline"],
            measure=table["metric"].map(names),
            mean=table["mean_diff"].map("{:+.3g}".format),
            holm=[
                f"[{lo:+.3g}, {hi:+.3g}]"
                for lo, hi in zip(
                    table["ci_low_corrected"], table["ci_high_corrected"], strict=True
                )
            ],
        )
        .set_index(["pair", "measure"])[["n_seeds", "mean", "holm", "verdict"]]
        .rename(columns={"n_seeds": "seeds", "holm": "Holm interval"})
    )


display(corrected_view(b_ablations, MEASURED_NAMES))


def ablation_sentences(table, names):
    """One line per pair: on which measures which side is better, and where nothing is shown."""
    lines = []
    for (method, baseline), rows in table.groupby(["method", "baseline"], sort=False):
        parts = []
        for verdict, who in (
            ("first better", f"`{method}` better"),
            ("second better", f"`{baseline}` better"),
            ("undecided", "not shown"),
        ):
            picked = [f"*{names[m]}*" for m in rows.loc[rows["verdict"] == verdict, "metric"]]
            if picked:
                parts.append(f"{who} on {', '.join(picked)}")
        n = int(rows["n_seeds"].max())
        lines.append(f"- `{method}` vs `{baseline}` ({n} seeds): " + "; ".join(parts) + ".")
    return "\n".join(lines)


display(Markdown(ablation_sentences(b_ablations, MEASURED_NAMES)))

# %% [markdown]
# What the measures mean, seen: the contexts of the nine **training** settings of one seed,
# projected by PCA, for `ria` and its no-intervention ablation, with the paper's future
# segment ($M = 5$, top) and without it ($M = 1$, bottom). Each colour is one setting. The
# contexts were stored by `ria analyse` with each run (`contexts.npz`), so no model is needed
# here; the ARI in each title is that run's stored final-step training-settings ARI.

# %% tags=["hide-input"]
FIGURE_SEED = 0
panels = [
    (BALANCED, "ria", "M = 5"),
    (BALANCED, "no_intervention", "M = 5"),
    (BALANCED_M1, "ria", "M = 1"),
    (BALANCED_M1, "no_intervention", "M = 1"),
]
available = [
    p for p in panels if (run_dir_for(p[0], "pendulum", p[1], FIGURE_SEED) / CONTEXTS).exists()
]
fig, axes = plt.subplots(2, 2, figsize=(10, 8.5), layout="constrained", squeeze=False)
panel_ari = {}
for ax, (root, method, segment) in zip(axes.flat, available, strict=False):
    c = load_contexts(run_dir_for(root, "pendulum", method, FIGURE_SEED) / CONTEXTS)
    train = ~c.is_test
    frame = b_runs if root == BALANCED else _m1_runs
    pick = (frame["env"] == "pendulum") & (frame["method"] == method)
    row = frame[pick & (frame["seed"] == FIGURE_SEED)].iloc[0]
    panel_ari[(method, segment)] = float(row["cluster_train_ari"])
    plot_embedding(
        c.Z[train],
        c.labels[train],
        method="pca",
        label_names=c.names,
        seed=FIGURE_SEED,
        ax=ax,
        title=f"{method}, {segment}: ARI {panel_ari[(method, segment)]:.2f}",
    )
for ax in list(axes.flat)[len(available) :]:
    ax.set_visible(False)
for ax in list(axes.flat)[1 : len(available)]:
    if ax.get_legend() is not None:
        ax.get_legend().remove()
plt.show()

# %% [markdown]
# Read the panels with their ARIs (in the titles), since a two-dimensional projection hides
# much. On this seed (seed 0, whose `ria` ARI at $M = 5$ is above `ria`'s mean over seeds,
# so the contrast is flattering), with $M = 5$, K-means recovers more of `ria`'s settings than
# of `no_intervention`'s; with $M = 1$ the ARI drops for both, and by more for
# `no_intervention`. That is one seed; the table above gives the verdicts over ten.

# %% tags=["remove-cell"]
assert len(available) == 4, available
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
_a = b_ablations.set_index(["method", "baseline", "metric"])["verdict"]
CLUSTERING = ["knn_train", "knn_test", "ari_train", "ari_test"]


def _verdicts(method, baseline):
    return _a[method, baseline]


# Without the future segment the intervention wins on all four clustering measures; the error
# is not shown.
assert (_verdicts("ria_m1", "no_intervention_m1")[CLUSTERING] == "first better").all()
assert _verdicts("ria_m1", "no_intervention_m1")["pred_error_norm_test"] == "undecided"
_m1_gap = comparison("ria_m1", "no_intervention_m1", "knn_train", b_ablations)["mean_diff"]
_m5_gap = comparison("ria", "no_intervention", "knn_train", b_answer)["mean_diff"]
assert _m1_gap > 3 * _m5_gap, (_m1_gap, _m5_gap)  # "about four times"
# The segment helps both methods' clustering, no_intervention's more (every measure).
assert (_verdicts("no_intervention", "no_intervention_m1")[CLUSTERING] == "first better").all()
assert (_verdicts("ria", "ria_m1")[["knn_train", "knn_test", "ari_train"]] == "first better").all()
for _m in CLUSTERING:
    _gain_none = comparison("no_intervention", "no_intervention_m1", _m, b_ablations)["mean_diff"]
    _gain_ria = comparison("ria", "ria_m1", _m, b_ablations)["mean_diff"]
    assert _gain_none > _gain_ria > 0, _m
# The head, the dist loss and the oracle: nothing shown but ria_symmetric's test-settings ARI.
_rest = b_ablations[
    b_ablations["method"].isin(
        ["ria_symmetric", "no_intervention_symmetric", "true_label_symmetric", "ria", "true_label"]
    )
    & ~b_ablations["baseline"].isin(["ria_m1"])
]
assert _cells(_rest, "verdict", "first better") == {("ria", "ari_test")}, _rest  # ria_symmetric
assert set(_rest.loc[_rest["verdict"] == "first better", "method"]) == {"ria_symmetric"}
assert not (_rest["verdict"] == "second better").any(), _rest
assert len(_rest) == 25, len(_rest)

# %% [markdown]
# **The future segment does most of the clustering, and the intervention matters most
# without it.** Without the segment ($M = 1$), `ria`'s contexts beat `no_intervention`'s on
# all four clustering measures, its lead in training-settings kNN accuracy about four times
# the lead at $M = 5$ (chapter's top). Adding the segment improves both methods' clustering,
# `no_intervention`'s on every measure and by more than `ria`'s: the segment gives the
# ablation most of what the intervention gives `ria`. Neither verdict reaches the test
# prediction error. **The symmetric head, the dist loss and the true-label oracle change
# little that five seeds can show**: of their 25 comparisons, one is decided, the symmetric
# head's better ARI on the test settings; in particular the oracle, told which samples share
# a setting, does not cluster measurably better than `ria` (it learns from the label only
# through the same heads, cause 2 below).

# %% [markdown]
# ### What the re-run says
#
# Read together, on the pendulum (every claim is one of the verdicts above, asserted in the
# hidden cells beside them):
#
# - **RIA's intervention makes the contexts name their setting more often** than the same
#   model without it, on the training and on the unseen test settings (the kNN accuracy); the
#   ARI and the test prediction error do not show it. Without the future segment the lead
#   shows on all four clustering measures, and on the training settings' kNN accuracy it is
#   about four times as large.
# - **Against the baselines**, RIA clusters better than TMCL on every clustering measure,
#   and not measurably better than CaDM, whose one-step test error is lower than RIA's
#   (the paper's ranking reversed, though not at the final step alone).
# - **Of the seven decided verdicts on the pairs the paper ranks, three hold on every other
#   reading**; four are fragile, each undecided at the final step alone.
# - **The ARI's distance to the paper's 0.937** depends first on which settings are
#   clustered: the same contexts reach it on two or three settings far apart (sets chosen
#   here to show that; the paper does not say which it clustered), and the ARI was still
#   rising at 3,000 steps.
# - **The heads, the dist loss and the oracle** make no difference that five seeds show, but
#   for the symmetric head's test-settings ARI.


# %% [markdown]
# ### HalfCheetah and Cripple HalfCheetah in the re-run
#
# The same reading for the two MuJoCo families, from the last lines of `results/study.sh`
# (planned: `ria`, `no_intervention` and CaDM at 5 seeds, `ria_symmetric` and TMCL at 3; the
# paragraph after "The answer first" says how many are stored). Per family, from the runs
# stored: the measures' table; the comparisons the paper ranks whose two methods are stored,
# Holm-corrected within the family; and which verdicts change under the pendulum's other
# readings (the final step alone, one curve point earlier, K-means refitted; `ria report
# results/study --robustness --rerun results/study_t2`), and the fourth, the repeat with
# other float rounding: as for the pendulum, `ria` and `no_intervention` at seeds 0-2 made
# again on two threads (`results/study_t2`), their six runs put in place of their originals.
# After each family's robustness sentence a line says how far those reruns moved, per
# measure, against the spread between seeds (the median |drift| over the std of the
# measure's five seeds, the two methods' stds averaged, as in the pendulum's table).

# %% tags=["remove-cell"]
_t2 = load_results(Path("..") / "results" / "study_t2")
assert set(_t2["env"]) == {"pendulum", "halfcheetah", "cripple_halfcheetah"}, set(_t2["env"])
assert (_t2.groupby("env").size() == 6).all(), _t2.groupby("env").size()

# %% tags=["hide-input"]
_all_runs = load_results(BALANCED)
_all_estimates = load_estimates(BALANCED)
mujoco_rerun = sorted(set(_all_runs["env"]) - {"pendulum"})
mujoco_answers, mujoco_ablations, mujoco_drift = {}, {}, {}
for env in mujoco_rerun:
    _runs_env = _all_runs[_all_runs["env"] == env]
    _est_env = _all_estimates[_all_estimates["env"] == env]
    display(Markdown(f"**{env}**, the re-run's measures (mean ± std over seeds):"))
    display(measured_table(_est_env, env))
    _pairs_env = tuple(
        p for p in PAIRS if p.paper_ranks and {p.method, p.baseline} <= set(_est_env["method"])
    )
    mujoco_answers[env] = measured_comparisons(_est_env, _runs_env, env, pairs=_pairs_env)
    display(corrected_view(mujoco_answers[env], MEASURED_NAMES))
    display(Markdown(answer_sentences(mujoco_answers[env], MEASURED_NAMES)))
    # The same second looks as the pendulum's (the two-thread repeat where it is stored):
    # pendulum's, standing in for another CPU.
    display(Markdown(robustness_sentence(load_robustness(BALANCED, env))))
    _drift_env = rerun_drift(BALANCED, Path("..") / "results" / "study_t2")
    _drift_env = _drift_env[_drift_env["env"] == env]
    if not _drift_env.empty:
        mujoco_drift[env] = drift_against_spread(_drift_env, _est_env)["median / std"]
        # Markdown, not print: printed lines of one cell are merged into one block, which
        # would put both families' lines after the first family's tables.
        display(
            Markdown(
                f"{env}, {len(_drift_env) // len(MEASURED)} reruns on two threads: median "
                "|drift| / seed-to-seed std, "
                + "; ".join(f"{name}: {r:.2g}" for name, r in mujoco_drift[env].items())
                + "."
            )
        )
    # The one ablation the plan stores on these families: the symmetric head.
    _abl_env = tuple(p for p in ABLATION_PAIRS if {p.method, p.baseline} <= set(_est_env["method"]))
    if _abl_env:
        mujoco_ablations[env] = measured_comparisons(_est_env, _runs_env, env, pairs=_abl_env)
        display(Markdown(f"**{env}**, the ablation stored (Holm within its own family):"))
        display(corrected_view(mujoco_ablations[env], MEASURED_NAMES))
        display(Markdown(ablation_sentences(mujoco_ablations[env], MEASURED_NAMES)))
if not mujoco_rerun:
    say(
        "No MuJoCo run of the re-run is stored yet; until they are, the earlier study's "
        "section on the two families (below) is the chapter's account of them."
    )

# %% [markdown]
# What the two families show beyond the verdicts, over every method stored: how often each
# method's contexts name their setting, beside chance; and, for HalfCheetah, where its test
# error comes from (per method, the mean and the median one-step error, normalised; the
# smallest mean error, over seeds, of a light test setting, mass and damping 0.2 to 0.5,
# below the training range, over the largest of a heavy one, 1.5 to 1.8, above it; and the
# smallest spread over seeds, std, of a light setting's error beside the largest of a heavy
# one's).

# %% tags=["hide-input"]
assert set(mujoco_rerun) == {"halfcheetah", "cripple_halfcheetah"}, mujoco_rerun
_mj_est = _all_estimates[_all_estimates["env"] != "pendulum"]
_mj_chance = (
    _all_runs[_all_runs["env"] != "pendulum"].groupby("env")[["chance_train", "chance_test"]].mean()
)
mujoco_knn = _mj_est.groupby(["env", "method"])[["knn_train", "knn_test"]].mean()
display(
    mujoco_knn.join(_mj_chance.rename(columns=lambda c: c.replace("_", " ")), on="env").map(
        "{:.3g}".format
    )
)
_hc_errors = load_setting_errors(BALANCED).query("env == 'halfcheetah' and split == 'test'")
_hc_settings = get_family("halfcheetah").settings("test")
_hc_errors = _hc_errors.assign(
    light=_hc_errors["setting"].map(lambda i: _hc_settings[i]["mass"] < 1)
)
_hc_per_setting = _hc_errors.groupby(["method", "setting", "light"])["normalised"].agg(
    ["mean", "std"]
)
_hc_per_setting = _hc_per_setting.reset_index()
_light = _hc_per_setting[_hc_per_setting["light"]].groupby("method")
_heavy = _hc_per_setting[~_hc_per_setting["light"]].groupby("method")
hc_sources = pd.DataFrame(
    {
        "test error, mean": _mj_est.query("env == 'halfcheetah'")
        .groupby("method")["pred_error_norm_test"]
        .mean(),
        "test error, median": _all_runs.query("env == 'halfcheetah'")
        .groupby("method")["pred_normalised_test_median"]
        .mean(),
        "light min / heavy max": _light["mean"].min() / _heavy["mean"].max(),
        "light min std": _light["std"].min(),
        "heavy max std": _heavy["std"].max(),
    }
)
display(hc_sources.map("{:.3g}".format))
_cr = mujoco_knn.loc["cripple_halfcheetah"]
# The runs whose contexts do not name the training settings (one TMCL seed merges them).
_cr_runs = _mj_est[_mj_est["env"] == "cripple_halfcheetah"]
cr_misses = _cr_runs[_cr_runs["knn_train"] < 0.97]
_cr_rest = _cr_runs[_cr_runs["knn_train"] >= 0.97]
_cr_chance = _mj_chance.loc["cripple_halfcheetah", "chance_test"]
_hc = mujoco_knn.loc["halfcheetah"]
_hcc = _mj_chance.loc["halfcheetah"]
_pend_knn = balanced.groupby("method")["knn_train"].mean()
_median = hc_sources["test error, median"]
_mean_hc = hc_sources["test error, mean"]
_ratio_hc = hc_sources["light min / heavy max"]
display(
    Markdown(
        "- On **Cripple HalfCheetah** the contexts of every run name the four training "
        "settings (which joint is crippled) all but perfectly (kNN accuracy "
        f"{_cr_rest['knn_train'].min():.3f} or more)"
        + "".join(
            f", but for `{r['method']}` seed {int(r['seed'])} ({r['knn_train']:.3f}, its "
            f"training-settings ARI {r['ari_train']:.2f}: it merges settings)"
            for _, r in cr_misses.iterrows()
        )
        + ", and no method names the two test settings (joints never crippled in training) "
        f"better than guessing: {_cr['knn_test'].min():.2f} to {_cr['knn_test'].max():.2f}, "
        f"against a chance of {_cr_chance:.2f}. Neither split leaves room to rank the methods "
        "by their contexts: on the one the runs are at the ceiling"
        + (" (all but that one)" if len(cr_misses) else "")
        + ", on the other at or below chance."
        f"\n- On **HalfCheetah** every method names its setting more often than chance on both "
        f"splits ({_hc['knn_train'].min():.3f} or more on the training settings, chance "
        f"{_hcc['chance_train']:.3f}; {_hc['knn_test'].min():.3f} or more on the test settings, "
        f"chance {_hcc['chance_test']:.3f}), but far less often than on the pendulum (where "
        f"every method's training-settings accuracy is {_pend_knn.min():.3f} or more)."
        "\n- HalfCheetah's mean test error rests on its light test settings: for every method, "
        "the mean error (over seeds) of each light setting is at least "
        f"{int(_ratio_hc.min())} times the largest of a heavy setting's (`{_ratio_hc.idxmin()}`; "
        f"the others over {int(_ratio_hc.drop(_ratio_hc.idxmin()).min() // 100 * 100)} times), "
        "and each light setting's spread over seeds exceeds every heavy one's. The median "
        f"one-step error is {_median.min():.3f} to {_median.max():.3f} across the methods, "
        f"where the means run from {_mean_hc.min():.3g} to {_mean_hc.max():.3g}: "
        f"`{_mean_hc.idxmin()}`'s mean is the lowest by far ({_mean_hc.min():.3g}, against "
        f"{_mean_hc.drop(_mean_hc.idxmin()).min():.3g} next), though its median is "
        + ("the highest" if _median.idxmax() == _mean_hc.idxmin() else "not the lowest")
        + ". Over three seeds, with the others' errors spread this wide, that gap decides "
        "nothing (the table of comparisons above)."
    )
)

# %% tags=["remove-cell"]
assert len(cr_misses) <= 1 and (cr_misses["ari_train"] < 0.5).all(), cr_misses  # "merges"
assert (_cr["knn_test"] <= _cr_chance).all(), _cr  # "at or below chance"
assert (_hc["knn_train"] > _hcc["chance_train"]).all(), _hc
assert (_hc["knn_test"] > _hcc["chance_test"]).all(), _hc
assert _hc["knn_train"].max() < _pend_knn.min() - 0.2, (_hc, _pend_knn)  # "far less often"
assert set(_hc_settings[i]["mass"] for i in _hc_errors["setting"]) == {
    0.2,
    0.3,
    0.4,
    0.5,
    1.5,
    1.6,
    1.7,
    1.8,
}
assert (_ratio_hc > 10).all(), _ratio_hc
assert (_ratio_hc.drop(_ratio_hc.idxmin()) > 100).all(), _ratio_hc  # "the others over 100"
# "the lowest by far, though its median is not the lowest; the gap decides nothing"
assert _mean_hc.min() < 0.1 * _mean_hc.drop(_mean_hc.idxmin()).min(), _mean_hc
assert _median.idxmin() != _mean_hc.idxmin(), _median
_vs_low = mujoco_answers["halfcheetah"].query(
    "baseline == @_mean_hc.idxmin() and metric == 'pred_error_norm_test'"
)
assert _mean_hc.idxmin() != "ria" and len(_vs_low) == 1, _vs_low
assert _vs_low["verdict"].iloc[0] == "undecided" and _vs_low["n_seeds"].iloc[0] == 3, _vs_low
assert (hc_sources["light min std"] > hc_sources["heavy max std"]).all(), hc_sources

# %% [markdown]
# ## The earlier study
#
# Before the re-run, the same methods and variants, and the two MuJoCo families, were
# trained at the same preset and measured the legacy way: one
# K-means fit (10 restarts) of the contexts of two episodes in each of five training settings
# and one test setting per group, at each run's final step; prediction errors on the first
# settings of a split; runs from many commits. Its answer to the same question, on its five
# metrics (the ARI on the training, test and pooled settings; the raw test and train
# prediction errors), with the same Holm correction over its fifteen comparisons:

# %% tags=["hide-input"]
comparisons = paired_comparisons(study, "pendulum", correction="none")
# The same comparisons, with each verdict read from the Holm-corrected interval.
corrected = paired_comparisons(study, "pendulum")
answer = corrected[corrected["paper_ranks"]]
display(
    plot_forest(
        answer,
        METRIC_NAMES,
        raw_label="raw 95% interval",
        corrected_label="Holm-corrected interval",
    )
)
display(Markdown(answer_sentences(answer, METRIC_NAMES)))

# %% tags=["remove-cell"]
# The figure's table is the chapter's: the same comparisons and numbers, Holm's verdicts.
_keys = ["method", "baseline", "metric", "n_seeds", "mean_diff", "ci_low", "ci_high"]
_keys += ["ci_low_corrected", "ci_high_corrected"]
pd.testing.assert_frame_equal(corrected[_keys], comparisons[_keys])
assert (corrected["verdict_raw"] == comparisons["verdict"]).all()
# Four methods, 10 seeds each, five metrics: fifteen comparisons, each corrected interval
# containing its raw one, at levels of 99.6-99.7% (section "Paired differences").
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
assert _cells(answer, "verdict", "agrees") == {("cadm", "ari_train"), ("tmcl", "pred_error_train")}
assert not _cells(answer, "verdict", "contradicts")
assert _cells(answer, "verdict_raw", "agrees") >= _cells(answer, "verdict", "agrees")
_raw_lead = answer[answer["baseline"] == "no_intervention"].set_index("metric")["verdict_raw"]
assert _raw_lead[_raw_lead != "undecided"].to_dict() == {"pred_error_test": "agrees"}
assert {b for b, m in _cells(answer, "verdict_raw", "agrees") if m == "ari_both"} == {"tmcl"}
assert _cells(answer, "verdict_raw", "contradicts") == {("cadm", "pred_error_train")}
_changed = answer[answer["verdict"] != answer["verdict_raw"]]
assert len(_changed) == 6 and (_changed["verdict"] == "undecided").all(), _changed

# %% [markdown]
# ## The earlier study in detail: does RIA cluster the environments better?
#
# The earlier study trained every model for 3,000 gradient steps (the budget chapter 5 chose
# from two pilot runs; the learning curves below show how far each method's measures still
# moved by then) and then measured what the paper's clustering and prediction-error tables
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
# pooled (5 training settings and one setting per test group, so k-means asks for nine
# clusters for the pendulum).
# Each cell is the mean ± std over seeds; the row `paper` under a method is the paper's
# figure. The paper's homogeneity column holds only 0 or 1 and is unreliable (chapter 7), so
# it is left out here (`ria report` prints it).


# %%
def clustering(env, split):
    """The clustering table of ``env``'s ``split``, under its title, without homogeneity."""
    display(Markdown(f"**{env}, clustering of z_hat, {split} settings**"))
    display(as_text(study_clustering_table(study, env, split)).drop(columns="homogeneity"))


for split in ("train", "test", "both"):
    clustering("pendulum", split)

# %% [markdown]
# ### Prediction error
#
# One-step MSE on held-out random-action transitions of the training and the (unseen) test
# settings. The paper reports only the test error, in a space it does not define: compare the
# order of methods, not the scale.

# %%
display(as_text(prediction_table(study, "pendulum"), fmt=".2e"))

# %% [markdown]
# ### Its paired differences, from raw intervals
#
# The earlier study's comparisons as this book read them before the re-run, from the raw 95%
# Student-t intervals (section "Paired differences with intervals"):

# %% tags=["hide-input"]
display(narrow(comparisons))
ranked = comparisons[comparisons["paper_ranks"]]
tally = ranked["verdict"].value_counts()
print(
    f"pairs the paper ranks: {len(ranked)} comparisons; read from raw 95% intervals: "
    + ", ".join(f"{v}: {n}" for v, n in tally.items())
)


# %% [markdown]
# The same raw-interval verdicts as sentences, generated from the table above (so they
# cannot disagree with it; the section's opening figure reads the Holm-corrected ones, which
# call fewer):


# %% tags=["hide-input"]
def verdict_sentences(table):
    """One Markdown line per pair the paper ranks: which metrics agree, contradict, or neither."""
    lines = []
    for (method, baseline), rows in table[table["paper_ranks"]].groupby(
        ["method", "baseline"], sort=False
    ):
        parts = []
        for verdict in ("agrees", "contradicts", "undecided"):
            names = [METRIC_NAMES[m] for m in rows.loc[rows["verdict"] == verdict, "metric"]]
            if names:
                parts.append(f"*{verdict}* on {', '.join(names)}")
        n = int(rows["n_seeds"].max())
        seeds = f"{n} seed" + ("s" if n != 1 else "")
        lines.append(f"- `{method}` vs `{baseline}` ({seeds}): " + "; ".join(parts) + ".")
    return "\n".join(lines)


display(Markdown(verdict_sentences(comparisons)))

# %% [markdown]
# ### Learning curves
#
# Every study run records its learning curve (`Config.curve_points`): the ARI of the
# training settings' contexts and the test prediction error after evenly spaced epochs. One
# line per method, the mean over seeds, the band spanning min to max:

# %%
fig = plot_curves(STUDY, "pendulum")
fig.suptitle("the earlier study (results/earlier/study), " + fig.get_suptitle())
display(fig)
curve_means = (
    load_curves(STUDY)
    .query("env == 'pendulum'")
    .groupby(["method", "steps"])["ari_train"]
    .mean()
    .unstack("method")
)
for method in ("ria", "cadm", "tmcl"):
    say(
        f"{method}: mean training-settings ARI {curve_means.loc[1800.0, method]:.2f} at 1,800 "
        f"steps, {curve_means.loc[3000.0, method]:.2f} at 3,000"
    )

# %% [markdown]
# Not every method has levelled off by 3,000 steps. `ria`'s mean ARI is about where it was
# at 1,800 steps, but CaDM's falls over the last third of the run and TMCL's still rises
# (the lines above). So any verdict on CaDM's or TMCL's ARI depends on the step it is read
# at: `ria`'s lead over CaDM at the final step, in the comparisons above, comes from that late
# fall. The re-run (section "The re-run: the pendulum at one commit") reads every run
# at the mean of its last three curve points instead, and counts which runs converged.

# %% tags=["remove-cell"]
_ari = curve_means
assert abs(_ari.loc[3000.0, "ria"] - _ari.loc[1800.0, "ria"]) < 0.03  # "about where it was"
assert _ari.loc[3000.0, "cadm"] < _ari.loc[1800.0, "cadm"] - 0.15  # "falls"
assert _ari.loc[3000.0, "tmcl"] > _ari.loc[1800.0, "tmcl"] + 0.1  # "still rises"
# "ria's lead over CaDM at the final step comes from that late fall": small at 1,800 steps.
assert _ari.loc[1800.0, "ria"] - _ari.loc[1800.0, "cadm"] < 0.1
assert _ari.loc[3000.0, "ria"] - _ari.loc[3000.0, "cadm"] > 0.2

# %% [markdown]
# ### HalfCheetah and Cripple HalfCheetah
#
# The same tables for the two MuJoCo families of the study, with fewer methods and seeds (the
# counts are printed under "Where the numbers come from"; a pair with fewer than two shared
# seeds is "undecided" by construction).
# `ria report results/earlier/study` prints them in full, with all three clustering splits.

# %% tags=["hide-input"]
other_families = [env for env in sorted(study["env"].unique()) if env != "pendulum"]
family_comparisons = {}
for env in other_families:
    clustering(env, "train")
    clustering(env, "test")
    display(Markdown(f"**{env}, one-step prediction error**"))
    display(as_text(prediction_table(study, env), fmt=".3g"))
    family_comparisons[env] = paired_comparisons(study, env, correction="none")
    display(Markdown(f"**{env}**\n\n" + verdict_sentences(family_comparisons[env])))
if not other_families:
    print("no other family stored yet")

# %% [markdown]
# On both MuJoCo families the one-step test error is several times the train error for
# every method, and on HalfCheetah tens to thousands of times. The held-out test transitions
# there are two episodes of 1,000 steps (`eval_transitions` = 2,000), in the first two test
# settings, which lie outside the training settings (HalfCheetah: a mass and damping far
# below the training range; Cripple HalfCheetah: joints never crippled in training); the
# lines below print them and the smallest ratio.

# %% tags=["hide-input"]
for env in other_families:
    fam, cfg_env = get_family(env), Config.for_scale("study", env=env)
    n_episodes = -(-cfg_env.eval_transitions // fam.episode_length)  # ceil
    ids = pick_settings(cfg_env, "test")[:n_episodes]
    ratio = (
        study[study["env"] == env]["pred_error_test"]
        / study[study["env"] == env]["pred_error_train"]
    ).min()
    say(
        f"{env}: test transitions from settings {[fam.settings('test')[i] for i in ids]}; "
        f"training range {fam.settings('train')[0]} ... {fam.settings('train')[-1]}; "
        f"test / train error at least {ratio:.0f}x"
    )

# %% tags=["remove-cell"]
for env in other_families:
    sub = study[study["env"] == env]
    assert (sub["pred_error_test"] > 2 * sub["pred_error_train"]).all(), env
    if env == "halfcheetah":
        assert (sub["pred_error_test"] > 10 * sub["pred_error_train"]).all()
        assert (sub["pred_error_test"] > 1000 * sub["pred_error_train"]).any()

# %% [markdown]
# What else the two families show, over every stored run of each (the ranges are printed
# below):
#
# - On **Cripple HalfCheetah** every method clusters the four training settings (which leg
#   joint is crippled) almost perfectly, and the two test settings (joints never crippled in
#   training) hardly better than chance: the context names the dynamics it was trained on,
#   but does not tell two new ones apart.
# - On **HalfCheetah** the contexts cluster poorly for every method, even on the training
#   settings, far below `ria` on the pendulum (its lowest training-settings ARI there is
#   printed beside).

# %% tags=["hide-input"]
for env in other_families:
    sub = study[study["env"] == env]
    say(
        f"{env}: training-settings ARI {sub['cluster_train_ari'].min():.3f} to "
        f"{sub['cluster_train_ari'].max():.3f}, test-settings ARI "
        f"{sub['cluster_test_ari'].min():.3f} to {sub['cluster_test_ari'].max():.3f} "
        f"({len(sub)} runs)"
    )
pendulum_ria = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
print(
    f"pendulum, ria: training-settings ARI at least {pendulum_ria['cluster_train_ari'].min():.3f}"
)
central = pd.concat(
    [
        t[(t["method"] == "ria") & (t["baseline"] == "no_intervention")]
        for t in family_comparisons.values()
    ]
)
counts = central["verdict"].value_counts()
say(
    f"ria vs no_intervention on these families ({int(central['n_seeds'].max())} seeds at most): "
    + ", ".join(f"{v}: {n}" for v, n in counts.items())
    + f" of {len(central)} comparisons"
)

# %% tags=["remove-cell"]
if "cripple_halfcheetah" in other_families:
    _c = study[study["env"] == "cripple_halfcheetah"]
    assert _c["cluster_train_ari"].min() > 0.95 and _c["cluster_test_ari"].max() < 0.15, _c
if "halfcheetah" in other_families:
    _h = study[study["env"] == "halfcheetah"]
    assert _h["cluster_train_ari"].max() < 0.45, _h["cluster_train_ari"]
    assert _h["cluster_train_ari"].max() < pendulum_ria["cluster_train_ari"].min() - 0.2

# %% [markdown]
# ### Its ablations
#
# The earlier study's ablations, the same switches as the re-run's (section "What each term
# does: the ablations in the re-run"), read from raw 95% intervals as this book read them
# before the re-run; section "What changed from the earlier study" sets them beside the
# re-run's verdicts.

# %%
m1 = study_m1.assign(method=study_m1["method"] + "_m1") if not study_m1.empty else study_m1
with_m1 = pd.concat([study, m1], ignore_index=True)
ablation_pairs = (
    Pair("ria_symmetric", "ria", False),
    Pair("no_intervention_symmetric", "no_intervention", False),
    Pair("true_label_symmetric", "true_label", False),
    Pair("ria", "ria_no_dist", False),
    Pair("ria", "ria_m1", False),
    Pair("ria_symmetric", "ria_symmetric_m1", False),
    Pair("no_intervention", "no_intervention_m1", False),
    Pair("ria_m1", "no_intervention_m1", False),
)
ablations = paired_comparisons(with_m1, "pendulum", pairs=ablation_pairs, correction="none")
display(narrow(ablations[ablations["metric"].isin(["ari_train", "ari_test", "pred_error_test"])]))

# %% [markdown]
# ### What changed from the earlier study
#
# The earlier study's figure (section "The earlier study") compared the same pairs on the
# ARIs and the raw test error; the re-run reads the
# ARIs on nine training settings and every test setting, best of 50 K-means restarts,
# averaged over three curve points, and the error on every setting. Verdict by verdict, on
# the measures both have:

# %% tags=["hide-input"]
SAME_MEASURE = {
    "ari_train": "ari_train",
    "ari_test": "ari_test",
    "pred_error_test": "pred_error_norm_test",
}
# The names of the shared measures; the error is raw in the earlier study, normalised in the
# re-run (their verdicts compare, their values do not).
SHARED_NAMES = {
    "ari_train": MEASURED_NAMES["ari_train"],
    "ari_test": MEASURED_NAMES["ari_test"],
    "pred_error_norm_test": "test prediction error (earlier: raw; re-run: normalised)",
}
_old = answer.set_index(["baseline", "metric"])["verdict"]
changes = pd.DataFrame(
    [
        {
            "pair": f"ria − {b}",
            "measure": SHARED_NAMES[new],
            "earlier study": _old.get((b, old), "—"),
            "re-run": _b[(b, new)],
        }
        for b in sorted({p.baseline for p in b_pairs})
        for old, new in SAME_MEASURE.items()
    ]
).set_index(["pair", "measure"])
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
_old_err = answer.set_index(["baseline", "metric"]).loc[("cadm", "pred_error_test")]
assert _old_err["mean_diff"] > 0 and _d["cadm", "pred_error_norm_test"] > 0
# Why the TMCL ones: the same sign before; corrected intervals narrower, by about 30% on the
# training settings (where the mean difference also grew) and by over 80% on the test ones.
_old_rows = answer.set_index(["baseline", "metric"])
_new_rows = b_answer.set_index(["baseline", "metric"])


def _width(row):
    return row["ci_high_corrected"] - row["ci_low_corrected"]


_shrink = {}
for _m in ("ari_train", "ari_test"):
    _o, _n = _old_rows.loc[("tmcl", _m)], _new_rows.loc[("tmcl", _m)]
    assert _o["mean_diff"] > 0 and _n["mean_diff"] > 0, _m
    _shrink[_m] = 1 - _width(_n) / _width(_o)
assert 0.25 < _shrink["ari_train"] < 0.35 and _shrink["ari_test"] > 0.8, _shrink
assert (
    _new_rows.loc[("tmcl", "ari_train"), "mean_diff"]
    > _old_rows.loc[("tmcl", "ari_train"), "mean_diff"]
)

# %% [markdown]
# Four verdicts changed, two against CaDM and two against TMCL. The earlier study's lead of
# `ria` over CaDM on the training-settings ARI is not shown by the re-run: the earlier figure
# read CaDM at one K-means fit of five settings at the final step, after CaDM's mean ARI had
# fallen late in training (the earlier study's learning curves above); averaged over three
# curve points,
# nine settings and 50 restarts, CaDM's mean training-settings ARI is level with `ria`'s (the
# re-run's table), where the earlier study had it far below. And the test prediction error,
# undecided in the earlier study (whose mean difference already had CaDM's error the lower),
# now reverses the paper's ranking: measured on every test setting with ten episodes each,
# CaDM predicts the unseen settings better than `ria` (though not at the final step alone).
# Against TMCL both ARI leads, undecided in the earlier study, now agree with the paper: their
# mean differences had the same sign before, and the re-run's corrected intervals are
# narrower (by about 30% on the training settings, where the mean difference also grew, and
# by over 80% on the test settings), since each run's ARI is now the mean of three curve
# points of 50 restarts on nine training settings and all sixteen test settings, where the
# earlier study had one fit at the final step, of five training settings and one test
# setting per group.
# The other verdicts on these measures are unchanged, and the re-run adds those the earlier
# study could not give: the kNN accuracy's leads of `ria` over `no_intervention` and TMCL. The
# earlier study's one other corrected verdict, `ria`'s lower training error than TMCL's, has
# no counterpart: the re-run's measures, fixed before its runs, include no training error.
#
# The levels moved too, for the reasons the verdicts did:

# %% tags=["hide-input"]
_ria_old = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
_ria_new = balanced[balanced["method"] == "ria"]
levels = {
    "train_old": _ria_old["cluster_train_ari"].mean(),
    "train_new": _ria_new["ari_train"].mean(),
    "test_old": _ria_old["cluster_test_ari"].mean(),
    "test_new": _ria_new["ari_test"].mean(),
}
display(
    Markdown(
        f"`ria`'s mean training-settings ARI was {levels['train_old']:.2f} in the earlier "
        f"study, on five settings, and is {levels['train_new']:.2f} in the re-run, on nine "
        f"nearer ones; its test-settings ARI was {levels['test_old']:.2f} on one setting per "
        f"test group (four) and is {levels['test_new']:.2f} on all sixteen, where K-means must "
        "split many more settings, several of them close together. The raw test error was the "
        "mean over the first ten test settings in list order, which leave out the heaviest "
        "group (whose errors dominate a mean), and is now over all sixteen; the verdicts read "
        "the error in the model's normalised space."
    )
)

# %% tags=["remove-cell"]
assert levels["train_old"] > levels["train_new"] and levels["test_old"] > levels["test_new"] + 0.2
_old_tmcl_train = answer.set_index(["baseline", "metric"]).loc[("tmcl", "pred_error_train")]
assert _old_tmcl_train["verdict"] == "agrees", _old_tmcl_train  # "one other corrected verdict"
assert set(_cells(answer, "verdict", "agrees")) == {
    ("cadm", "ari_train"),
    ("tmcl", "pred_error_train"),
}
assert "pred_error_train" not in MEASURED and "pred_error_norm_train" not in MEASURED

# %% [markdown]
# The ablations, pair by pair on the same three measures: the earlier study's verdict as this
# book read it (from the raw 95% interval), the re-run's from its raw interval, and the
# re-run's verdict, from the Holm-corrected one:

# %% tags=["hide-input"]
_old_abl = ablations.set_index(["method", "baseline", "metric"])["verdict"]
_new_abl = b_ablations.set_index(["method", "baseline", "metric"])
abl_changes = pd.DataFrame(
    [
        {
            "pair": f"{p.method} − {p.baseline}",
            "measure": SHARED_NAMES[new],
            "earlier study (raw)": _old_abl[(p.method, p.baseline, old)],
            "re-run (raw)": _new_abl.loc[(p.method, p.baseline, new), "verdict_raw"],
            "re-run": _new_abl.loc[(p.method, p.baseline, new), "verdict"],
        }
        for p in ABLATION_PAIRS
        if (p.method, p.baseline)
        in set(zip(ablations["method"], ablations["baseline"], strict=True))
        for old, new in SAME_MEASURE.items()
    ]
).set_index(["pair", "measure"])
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

# %% [markdown]
# No ablation verdict is reversed. The differences are of two kinds (the line under the
# table counts them): verdicts the earlier study called from a raw interval that the re-run
# leaves undecided (the third column says whether its raw interval or only its correction over
# the family of forty does), and verdicts the earlier study could not give that the re-run's
# finer measurement decides. The earlier study's claims that the
# dist loss costs test prediction error and that the symmetric head lowers the oracle's are
# among the first kind: the re-run does not show them.

# %% [markdown]
# On the two MuJoCo families, the earlier study's verdicts as this book read them (raw 95%
# intervals; ARIs of one K-means fit at the final step, the raw test error of two episodes in
# the most extreme test settings) beside the re-run's Holm-corrected ones, on the measures
# both have and the pairs both stored ("—": the earlier study has no such pair):

# %% tags=["hide-input"]
_mj_rows = []
for env in mujoco_rerun:
    _old_env = family_comparisons.get(env, pd.DataFrame(columns=["method", "baseline"]))
    _old_env = _old_env[_old_env["method"] == "ria"].set_index(["baseline", "metric"])
    _new_env = mujoco_answers[env].set_index(["baseline", "metric"])
    for b in dict.fromkeys(mujoco_answers[env]["baseline"]):
        for old, new in SAME_MEASURE.items():
            _mj_rows.append(
                {
                    "family": env,
                    "pair": f"ria − {b}",
                    "measure": SHARED_NAMES[new],
                    "earlier seeds": int(_old_env["n_seeds"].get((b, old), 0)),
                    "earlier study (raw)": _old_env["verdict"].get((b, old), "—"),
                    "re-run (raw)": _new_env.loc[(b, new), "verdict_raw"],
                    "re-run": _new_env.loc[(b, new), "verdict"],
                }
            )
mujoco_changes = pd.DataFrame(_mj_rows).set_index(["family", "pair", "measure"])
display(mujoco_changes)
_mj_both = mujoco_changes[mujoco_changes["earlier study (raw)"] != "—"]
mujoco_changed = _mj_both[_mj_both["earlier study (raw)"] != _mj_both["re-run"]]
mujoco_changed_raw = _mj_both[_mj_both["earlier study (raw)"] != _mj_both["re-run (raw)"]]
mujoco_knn_rows = sum(int(t["metric"].str.startswith("knn").sum()) for t in mujoco_answers.values())
# The earlier study's one decided MuJoCo verdict on a paper-ranked pair, on a measure the
# re-run's verdicts do not include (the pooled ARI), read the same way in the re-run.
_pooled = {"ari_both": ("ari_both", True)}
pooled_old = family_comparisons.get("halfcheetah")
pooled_new = (
    paired_comparisons(
        _all_estimates, "halfcheetah", pairs=PAIRS[:1], metrics=_pooled, correction="none"
    )
    if "halfcheetah" in mujoco_rerun
    else None
)
_one_seed = int((_mj_both["earlier seeds"] < 2).sum())
say(
    f"{len(mujoco_changed)} of the {len(_mj_both)} verdicts both studies give differ after the "
    f"re-run's correction, {len(mujoco_changed_raw)} read raw against raw ({_one_seed} of the "
    "earlier ones rest on a single shared seed, undecided by construction; every earlier one "
    f"is {', '.join(sorted(set(_mj_both['earlier study (raw)'])))}); "
    f"{len(mujoco_changes) - len(_mj_both)} rows have no earlier pair, and the re-run's "
    f"{mujoco_knn_rows} kNN comparisons on these families have no earlier measure"
)

# "its one decided verdict there" (the summary): the earlier study's only decided MuJoCo
# verdict on a pair the paper ranks.
_old_decided = [
    (env, r["baseline"], r["metric"], r["verdict"])
    for env, t in family_comparisons.items()
    for _, r in t[(t["method"] == "ria") & (t["verdict"] != "undecided")].iterrows()
]
assert _old_decided == [("halfcheetah", "no_intervention", "ari_both", "contradicts")], _old_decided
assert "ari_both" not in MEASURED  # "a measure the re-run's verdicts leave out"


def raw_reading(row):
    """A comparison row as "+0.012 [-0.030, +0.054] (5 seeds, raw), undecided"."""
    return (
        f"{row['mean_diff']:+.3g} [{row['ci_low']:+.3g}, {row['ci_high']:+.3g}] "
        f"({int(row['n_seeds'])} seeds, raw), {row['verdict']}"
    )


if pooled_new is not None and len(pooled_new):
    pooled_old_row = pooled_old.set_index(["baseline", "metric"]).loc[
        ("no_intervention", "ari_both")
    ]
    pooled_new_row = pooled_new.iloc[0]
    display(
        Markdown(
            "The verdicts that differ when both studies are read raw: "
            + (
                "; ".join(
                    f"{env}, {pair} on *{measure}*: earlier *{r['earlier study (raw)']}*, "
                    f"re-run *{r['re-run (raw)']}* raw and *{r['re-run']}* corrected"
                    for (env, pair, measure), r in mujoco_changed_raw.iterrows()
                )
                if len(mujoco_changed_raw)
                else "none"
            )
            + ". The earlier study's one decided verdict on these families' ranked pairs "
            "(read raw, as the book read it then) was on a measure the re-run's verdicts leave "
            "out, the ARI of the training and test settings pooled: `ria` below "
            "`no_intervention` on HalfCheetah, "
            f"{raw_reading(pooled_old_row).rsplit(', ', 1)[0]}. Read the same raw way, the "
            f"re-run gives {raw_reading(pooled_new_row)}."
        )
    )


# %% [markdown]
# ## Why the book's first runs could not show it: four root causes
#
# The first versions of this book trained every model for 770 gradient steps with one-step
# targets ($M = 1$) and the paper's concat head, and their outputs contradicted the paper:
# the true-label oracle clustered worst, the head's logits did not separate pair types, the
# ACDE ranked two trajectories of one setting as farther apart than trajectories of
# different settings, and the dist loss rose. The stored sweep of those runs has been retired
# with their preset, so what follows is history: the causes found, each told with what the
# library's tests and the study measure today. The re-run's means over seeds of the measures
# the causes refer to, on the pendulum, at each run's final step (the ARIs best of 50
# K-means restarts on the nine training settings and, pooled, with every test setting):

# %% tags=["hide-input"]
probe_columns = {
    "cluster_ari": "ARI, pooled",
    "cluster_train_ari": "ARI, train settings",
    "w_auroc": "AUROC of w",
    "head_auroc": "AUROC of the head",
}
causes = b_runs.groupby("method")[list(probe_columns)].mean().rename(columns=probe_columns)
causes = causes.loc[[m for m in METHODS if m in causes.index]]
display(causes.round(3))


# %% [markdown]
# **1. The relational head cannot express similarity.** The paper's head is one linear
# layer on $[\hat z_i; \hat z_j]$, so its logit is $u(\hat z_i) + v(\hat z_j) + c$: additive.
# For any two contexts $a, b$, $\text{logit}(a,a) + \text{logit}(b,b) = \text{logit}(a,b) +
# \text{logit}(b,a)$, so it can never score both "same" pairs above both "different" pairs.
# On balanced, perfectly clustered contexts its best fit is the base rate: $u = v = 0$, and the
# relation loss then gives $\hat z$ no gradient at all (`tests/test_head_gradient.py`: the
# gradient to $\hat z$ is below $10^{-14}$ for the concat head (chapter 4 prints it), about
# $0.1$ for the symmetric head, whose logit falls with $\|P\hat z_i - P\hat z_j\|^2$). That is
# why the head's logits did not separate pair types (chapter 4), and why, even after 3,000
# steps, the concat head's AUROC stays below 0.7 (the last column; 0.5 is chance) while the
# symmetric head's is far above it.

# %% tags=["remove-cell"]
_head = causes["AUROC of the head"].dropna()
assert (_head[[m for m in _head.index if not m.endswith("_symmetric")]] < 0.7).all(), _head
for m in ("ria", "no_intervention", "true_label"):
    assert mean_of(b_runs, m, "head_auroc") < 0.7, (m, mean_of(b_runs, m, "head_auroc"))
    sym = f"{m}_symmetric"
    assert mean_of(b_runs, sym, "head_auroc") > mean_of(b_runs, m, "head_auroc") + 0.1, m

# %% [markdown]
# **2. Why the oracle had no advantage.** `true_label` is told which samples share an
# environment, but it learns from that label only through the same concat head (cause 1),
# which cannot use it, and through its dist loss. In the re-run, after 3,000 steps,
# `true_label` clusters the training settings about as well as `ria`, not better (its mean
# ARI within 0.1 of `ria`'s, the table above; none of its five comparisons with `ria` is
# decided, section "What each term does: the ablations in the re-run"), and with the
# symmetric head, which can use the label, it is not measurably better either.

# %% tags=["remove-cell"]
_oracle_gap = mean_of(b_runs, "true_label", "cluster_train_ari") - mean_of(
    b_runs, "ria", "cluster_train_ari"
)
assert -0.1 < _oracle_gap <= 0, _oracle_gap
assert (_verdicts("true_label", "ria") == "undecided").all()
assert (_verdicts("true_label_symmetric", "true_label") == "undecided").all()

# %% [markdown]
#
# **3. Why the ACDE can rank a batch the wrong way round.** One batch is one draw (chapter 3
# counts how often this build's model inverts the order over many batches). The
# AUROC of $w$ says how often a same-environment pair is more similar than a
# different-environment pair over *all* pairs. In the re-run it is well above chance but below
# 0.9 for every method, so a single batch can still rank a pair the wrong way round. It is
# about as high for the methods without any intervention (`no_intervention` and
# `no_intervention_symmetric`, within 0.03 of `ria`): the separation of environments by the
# ACDE comes from the model learning to use $\hat z$, not from the intervention term.

# %% tags=["remove-cell"]
_w = causes["AUROC of w"].dropna()
assert _w.between(0.7, 0.9).all(), _w
for m in ("no_intervention", "no_intervention_symmetric"):
    assert abs(_w[m] - _w["ria"]) < 0.03, (m, _w[m], _w["ria"])

# %% [markdown]
# **4. Why the dist loss rose.** Every ACDE starts near 0, because an untrained $\hat f$
# ignores $\hat z$, and grows as $\hat f$ learns to use it; the dist loss is one of them.
# Relative to the mean ACDE of all pairs it falls (chapter 5 measures both, live and in the
# stored study runs). It was never a bug, but the book's text said the raw value falls.
#
# None of the four was a coding error. Cause 1 is a property of the paper's head, which the
# `ria` method keeps because it is the paper's (`ria_symmetric` is the alternative). What was
# missing was Algorithm 1's future segment ($M = 1$ instead of the authors' $M = 5$), now the
# `future_length` knob with its tests (`tests/test_future.py`: a hand-built batch shows the
# alignment, and $M = 1$ reproduces the earlier losses bit for bit); its effect is the
# $M = 1$ ablation above.

# %% [markdown]
# ## Returns: the paper's Table 1, at a protocol this CPU affords
#
# The study trains on random-action data and runs no planner, so it measures no returns. The
# returns runs do: Algorithm 1 at the `returns` preset, whose protocol and reading chapter 6
# fixed before they ran ("The protocol of the returns table"): 5 iterations (iteration 0
# collects 5 random-action episodes, iterations 1-4 collect 5 MPC episodes each in freshly
# drawn training settings), the
# study's networks, losses, $\beta$ and $M = 5$, and the final evaluation on all 16 test
# settings, one episode each, the same episodes for every method. They are stored in
# `results/returns/` (`bash results/returns.sh`, resumable; `ria report results/returns`
# prints this section's tables and writes `results/returns/pendulum/returns.png`).

# %% tags=["hide-input"]
RETURNS = Path("..") / "results" / "returns"
_returns_all = load_results(RETURNS)  # both families; each section reads its own
returns_runs = _returns_all[_returns_all["env"] == "pendulum"]
hc_runs = _returns_all[_returns_all["env"] == "halfcheetah"]
_per_method = returns_runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
say(
    f"{len(returns_runs)} runs stored; commits: "
    + ", ".join(c[:10] for c in sorted(returns_runs["commit"].unique()))
    + f"; clean tree: {bool(returns_runs['clean'].all())}; seeds per method: "
    + "; ".join(f"{m} {seeds}" for m, seeds in _per_method.items())
)
display(returns_table(returns_runs, "pendulum"))
display(plot_return_curves(RETURNS, "pendulum"))
plt.close("all")

# %% tags=["hide-input"]
_hc_cost = json.loads(
    (Path("..") / "bench" / "results" / "returns_cost-halfcheetah.json").read_text()
)
say(
    f"HalfCheetah: one run of the same preset costs about {_hc_cost['protocol_minutes']:.0f} "
    "minutes of one core (bench/results/returns_cost-halfcheetah.json, projected from its "
    f"measured phases), so the last lines of results/returns.sh, ria, cadm and pets at 3 seeds "
    f"each, take about {9 * _hc_cost['protocol_minutes'] / 60:.0f} hours of one core; "
    f"{len(hc_runs)} of those 9 runs are stored (the HalfCheetah section below reads them), "
    "so the tables up to there read the pendulum only."
)

# %% tags=["hide-input"]
say("Test return per test setting (mass, length), mean over seeds:")
display(setting_returns_table(RETURNS, "pendulum").round(0))

# %% tags=["remove-cell"]
assert returns_runs["commit"].nunique() == 1 and returns_runs["clean"].all()
assert (returns_runs["scale"] == "returns").all()
assert returns_runs["test_return"].notna().all() and study["test_return"].isna().all()

# %% [markdown]
# The comparisons the paper ranks, read as chapter 6 fixed: RIA minus the other method per
# shared seed (only the seeds both methods ran, so a difference can take the other sign from
# the table's means over all of each method's seeds), the 95% Student-t interval and the
# Holm-corrected one over the ranked pairs present (a family of its own, apart from the
# study's fifteen: another measure, other runs), the verdict from the corrected interval. Of
# the six pairs, five are ranked by the paper; RIA against the true-label oracle is compared
# but not ranked (the paper calls the two comparable), so it stays out of the Holm family. A
# pair whose runs are not stored yet is named:

# %% tags=["hide-input"]
return_cmp = return_comparisons(returns_runs, "pendulum")
_present = set(returns_runs["method"])
missing_pairs = [f"ria − {p.baseline}" for p in RETURN_PAIRS if p.baseline not in _present]


def _interval(lows, highs):
    """ "[-12, +34]" per row; "n/a" where one shared seed leaves no interval."""
    return [
        "n/a" if pd.isna(a) else f"[{a:+.0f}, {b:+.0f}]" for a, b in zip(lows, highs, strict=True)
    ]


RETURN_WORDS = {
    "agrees": "RIA earns more, as the paper says",
    "contradicts": "{baseline} earns more, against the paper",
    "undecided": "not shown at {n} seeds (the interval contains 0)",
    "one seed": "no interval yet (one shared seed)",
    "first better": "RIA earns more (the paper does not rank this pair)",
    "second better": "{baseline} earns more (the paper does not rank this pair)",
}


def _word(row):
    """The key of RETURN_WORDS for a comparison: its verdict, or "one seed" (no interval)."""
    return row["verdict"] if row["n_seeds"] > 1 else "one seed"


def show_return_comparisons(cmp):
    """Display a family's paired comparisons of test return: a table (mean difference, raw and
    Holm intervals, verdict), then one line per pair that says what its verdict reads."""
    if cmp.empty:
        return
    display(
        cmp.assign(
            pair=cmp["method"] + " − " + cmp["baseline"],
            mean=cmp["mean_diff"].map("{:+.0f}".format),
            raw=_interval(cmp["ci_low"], cmp["ci_high"]),
            holm=_interval(cmp["ci_low_corrected"], cmp["ci_high_corrected"]),
        )
        .set_index("pair")[["n_seeds", "mean", "raw", "holm", "verdict"]]
        .rename(columns={"raw": "95% interval", "holm": "Holm interval"})
    )
    display(
        Markdown(
            "\n".join(
                f"- RIA − {r['baseline']}: {r['mean_diff']:+.0f} over {r['n_seeds']} "
                + ("seed" if r["n_seeds"] == 1 else "seeds")
                + (
                    (
                        f", Holm interval [{r['ci_low_corrected']:+.0f}, "
                        f"{r['ci_high_corrected']:+.0f}]: "
                        if r["paper_ranks"]
                        else f", 95% interval [{r['ci_low']:+.0f}, {r['ci_high']:+.0f}] (not "
                        "ranked, so not corrected): "
                    )
                    if r["n_seeds"] > 1
                    else ": "
                )
                + RETURN_WORDS[_word(r)].format(baseline=r["baseline"], n=r["n_seeds"])
                + "."
                for _, r in cmp.iterrows()
            )
        )
    )


show_return_comparisons(return_cmp)
say("pairs with no runs stored yet: " + (", ".join(missing_pairs) if missing_pairs else "none"))

# %% tags=["remove-cell"]
_pets = return_cmp.set_index("baseline").loc["pets"]
paper_gap = paper.TEST_RETURNS["pendulum"]["RIA"] - paper.TEST_RETURNS["pendulum"]["PETS"]
assert _pets["n_seeds"] >= 3, _pets  # an interval, at the seeds stored
_excludes_gap = bool(_pets["ci_high_corrected"] < paper_gap)  # the text says which
_pets_half_width = (_pets["ci_high_corrected"] - _pets["ci_low_corrected"]) / 2
_pets_wide = bool(_pets_half_width > 2 * abs(_pets["mean_diff"]))  # the text says which
PETS_WORDS = {
    "undecided": "neither is shown to plan better than the other at these seeds",
    "agrees": "RIA plans better than PETS here, as the paper says",
    "contradicts": "PETS plans better than RIA here, against the paper",
}
_with_interval = return_cmp[return_cmp["n_seeds"] > 1]  # a pair at one shared seed has none
# The table as results/returns.sh plans it: 10 seeds of ria, 5 of every other method.
_planned_seeds = {p.baseline: 5 for p in RETURN_PAIRS} | {"ria": 10}
_complete = returns_runs.groupby("method")["seed"].nunique().to_dict() == _planned_seeds
_ranked = _with_interval[_with_interval["paper_ranks"]]  # the Holm family
_undecided = _ranked[_ranked["verdict"] == "undecided"]
_agrees = list(_ranked.loc[_ranked["verdict"] == "agrees", "baseline"])
_contradicts = list(_ranked.loc[_ranked["verdict"] == "contradicts", "baseline"])
assert len(_agrees) + len(_contradicts) + len(_undecided) == len(_ranked)  # every verdict said
_half_widths = (_undecided["ci_high_corrected"] - _undecided["ci_low_corrected"]) / 2
_far_wider = bool((_half_widths > 2 * _undecided["mean_diff"].abs()).all())  # the text says which


def _names(baselines):
    """ "`a`", "`a` and `b`", "`a`, `b` and `c`"."""
    names = [f"`{b}`" for b in baselines]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _decided_sentence():
    """What the Holm verdicts of the ranked pairs say, in words."""
    decided = []
    if _agrees:
        decided.append(f"RIA earns more than {_names(_agrees)}, as the paper says")
    if _contradicts:
        decided.append(f"{_names(_contradicts)} earn(s) more than RIA, against the paper")
    if decided:
        n = len(_agrees) + len(_contradicts)
        text = f"**{n} of the {len(_ranked)} ranked pairs are decided**: " + "; ".join(decided)
        text += f"; the other {len(_undecided)} are not shown" if len(_undecided) else ""
    else:
        text = "**No ranked pair is decided" + ("" if _complete else " yet") + "**"
    if not len(_undecided):
        return text + "."
    wide = "is far wider than its mean difference" if _far_wider else "contains 0"
    which = "every undecided pair's corrected interval" if decided else "every corrected interval"
    return text + f": {which} {wide}."


# %% tags=["hide-input"]
display(
    Markdown(
        f"**RIA against PETS ({_pets['n_seeds']} shared seeds):** after 5 iterations their "
        f"mean returns differ by {_pets['mean_diff']:+.0f} per seed (RIA minus PETS), and the "
        f"Holm interval, [{_pets['ci_low_corrected']:+.0f}, {_pets['ci_high_corrected']:+.0f}] "
        f"over the {len(_ranked)} ranked pairs"
        + ("" if _complete else " with an interval so far")
        + ", is "
        + ("far wider than that difference" if _pets_wide else "not much wider than that")
        + ". It "
        + ("excludes" if _excludes_gap else "contains")
        + f" a lead as large as the paper's ({paper_gap:.1f}, after 20 iterations): "
        + PETS_WORDS[_pets["verdict"]]
        + ". "
        + _decided_sentence()
    )
)

# %% [markdown]
# How far is that from the paper? For each ranked pair whose two returns the paper's Table 1
# gives (it gives none for `no_intervention` and `tmcl_no_adapt`), the paper's gap (RIA's
# return minus the other's, after 20 iterations) beside ours, and whether our Holm interval
# contains it; then the order of the methods' mean returns here:

# %% tags=["hide-input"]
_paper_returns = paper.TEST_RETURNS["pendulum"]


def _paper_gap(baseline):
    """RIA's return minus ``baseline``'s in the paper's Table 1 (None where it gives none)."""
    name = paper.METHOD_NAMES.get(baseline)
    return _paper_returns["RIA"] - _paper_returns[name] if name in _paper_returns else None


paper_gaps = pd.DataFrame(
    [
        {
            "pair": f"ria − {r['baseline']}",
            "paper gap": _paper_gap(r["baseline"]),
            "our mean difference": r["mean_diff"],
            "Holm interval": f"[{r['ci_low_corrected']:+.0f}, {r['ci_high_corrected']:+.0f}]",
            "contains the paper gap": bool(
                r["ci_low_corrected"] <= _paper_gap(r["baseline"]) <= r["ci_high_corrected"]
            ),
        }
        for _, r in _ranked.iterrows()
        if _paper_gap(r["baseline"]) is not None
    ]
).set_index("pair")
display(paper_gaps.round(1))
_order = returns_runs.groupby("method")["test_return"].mean().sort_values(ascending=False)
ria_rank = list(_order.index).index("ria") + 1
say(
    "mean test return, highest first: "
    + ", ".join(f"{m} {v:.0f}" for m, v in _order.items())
    + f" (ria: {ria_rank} of {len(_order)})"
)


def _gap_list(pairs):
    items = [f"`{p}` ({paper_gaps.loc[p, 'paper gap']:+.0f})" for p in pairs]
    if not items:
        return "none"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


_excluded = list(paper_gaps.index[~paper_gaps["contains the paper gap"]])
_kept = list(paper_gaps.index[paper_gaps["contains the paper gap"]])
_below = list(_ranked.loc[_ranked["mean_diff"] < 0, "baseline"])
display(
    Markdown(
        f"Here `ria`'s mean return ranks {ria_rank} of {len(_order)}, and its mean difference "
        f"is negative against {_names(_below) + ' among' if _below else 'none of'} the ranked "
        "baselines. Of the paper's gaps, our corrected intervals **exclude** "
        + _gap_list(_excluded)
        + ", and contain "
        + _gap_list(_kept)
        + "."
        + (
            " Where an interval excludes the paper's gap, RIA's lead at this protocol is "
            "smaller than the paper reports, whatever its sign."
            if _excluded
            else ""
        )
    )
)

# %% tags=["remove-cell"]
# "smaller than the paper reports": every excluded gap lies above its interval.
for _p in _excluded:
    _row = _ranked.set_index("baseline").loc[_p.split(" − ")[1]]
    assert _row["ci_high_corrected"] < paper_gaps.loc[_p, "paper gap"], _p

# %% [markdown]
# The pilot's one seed (chapter 6: RIA ahead of PETS by 290 after 8 iterations, in every test
# setting) would fit a gap that opens with more data; this table, stopped at 5 iterations,
# cannot test that. The pair that asks whether the intervention helps planning is RIA against
# `no_intervention` (the same model and losses without eq. 6's weights and the dist loss); its
# line above gives its interval.

# %% [markdown]
# What these verdicts can say: which method plans best on unseen dynamics after 5 iterations
# of Algorithm 1 (5 random-action and 20 MPC episodes), one episode per test setting; not
# which method ends highest after the paper's 20 iterations of 10 episodes, where the
# pilot's `ria` curve had not yet stopped climbing (chapter 6). Each pair is read on the seeds
# both of its methods ran. Chapter 6's reading corrects over all five ranked pairs, at 10 seeds
# for `ria` and 5 for the others: `ria`'s five extra seeds enter its mean in the table, not the
# paired differences, which use the seeds both methods ran. The Holm family and the seeds each
# pair rests on:

# %% tags=["hide-input"]
_n_ranked = sum(p.paper_ranks for p in RETURN_PAIRS)
_seeds_now = sorted({int(n) for n in _ranked["n_seeds"]})
say(
    f"ranked pairs in the Holm family: {len(_ranked)} of {_n_ranked}; shared seeds per pair: "
    + ", ".join(map(str, _seeds_now))
    + (
        " (the whole family, so further runs narrow the intervals only through more seeds)"
        if len(_ranked) == _n_ranked
        else " (fewer comparisons than the protocol's: each landing pair widens the others)"
    )
)

# %% [markdown]
# Does a better model plan better here? Each run's test prediction error (normalised, on
# held-out episodes of every test setting, as in the study) against its test return:

# %% tags=["hide-input"]
fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
_colours = method_colors(returns_runs["method"].unique())  # the book's one colour per method
for method, runs_m in returns_runs.groupby("method"):
    ax.scatter(
        runs_m["pred_normalised_test_mean"],
        runs_m["test_return"],
        label=method,
        s=25,
        color=_colours[method],
    )
ax.set(
    xlabel="test prediction error (normalised; lower is better)",
    ylabel="test return (higher is better)",
    title="returns runs: model error against return, one dot per run",
)
ax.legend(fontsize="small")
plt.show()
error_return_corr = float(
    returns_runs[["pred_normalised_test_mean", "test_return"]].corr(method="spearman").iloc[0, 1]
)
say(
    f"rank correlation of test error and test return over the {len(returns_runs)} runs: "
    f"{error_return_corr:+.2f}"
)
_rho, error_return_p = spearmanr(
    returns_runs["pred_normalised_test_mean"], returns_runs["test_return"]
)
assert abs(_rho - error_return_corr) < 1e-9  # the same statistic

# %% tags=["hide-input"]
display(
    Markdown(
        f"Over these {len(returns_runs)} runs the rank correlation of test error and test "
        f"return is {error_return_corr:+.2f} (p = {error_return_p:.2f}, Spearman's test of no "
        "correlation). "
        + (
            "That is no evidence that a run with a lower test error plans better: at this "
            "protocol the one-step error on held-out random-action episodes is no detectable "
            "guide to which run earns the higher return, so a method's lead in prediction error "
            "(the study's tables) need not carry over to returns."
            if error_return_p > 0.05
            else (
                "Runs with a lower test error earn higher returns: the model's one-step error "
                "predicts its planning here."
                if error_return_corr < 0
                else "Runs with a higher test error earn higher returns, the opposite of what a "
                "better model should give."
            )
        )
    )
)

# %% [markdown]
# A run's mean test error, though, is an average over settings whose errors differ by orders
# of magnitude: the heaviest, shortest pendulums lie far outside the training range, and
# their errors dwarf the others', so the mean says little about the settings where returns
# are won or lost. The same question **per test group** (four settings each), read after the
# tables above, so it decides nothing (raw intervals, no verdict): each method's mean return
# and test error in each group, RIA's paired difference of return against each other method
# there, and within each group the rank correlation of error and return over all runs.

# %% tags=["hide-input"]
group_names = return_group_names("pendulum")
_groups = list(group_names)
g_returns = group_returns(RETURNS, "pendulum")
g_errors = group_errors(RETURNS, "pendulum")
ret_by_group = g_returns.groupby("method")[_groups].mean().rename(columns=group_names)
err_by_group = g_errors.groupby("method")[_groups].mean().rename(columns=group_names)
display(Markdown("Test return per test group, mean over seeds (higher is better):"))
display(ret_by_group.T.round(0))
display(
    Markdown(
        "Test prediction error (normalised) per test group, mean over seeds (lower is better):"
    )
)
display(err_by_group.T.map("{:.3g}".format))
group_cmp = group_return_comparisons(RETURNS, "pendulum")
# No correction: the corrected interval drawn is the raw one.
_raw_only = group_cmp.assign(ci_low_corrected=group_cmp["ci_low"])
_raw_only["ci_high_corrected"] = group_cmp["ci_high"]
_forest = plot_forest(
    _raw_only, group_names, raw_label="raw 95% interval", corrected_label="(no correction)"
)
display(
    Markdown(
        "RIA minus each method, test return per test group, over the seeds both ran "
        "(exploratory: the colour and word at the right read each raw interval, and decide "
        "nothing):"
    )
)
display(_forest)
_both = g_returns.merge(g_errors, on=["env", "method", "seed"], suffixes=("_return", "_error"))


def _group_rho(frame):
    """Spearman's rho and p of error against return within each group, over ``frame``'s runs."""
    rows = {}
    for g in _groups:
        rho, p = spearmanr(frame[f"{g}_error"], frame[f"{g}_return"])
        rows[group_names[g]] = {"rho": rho, "p": p}
    return pd.DataFrame(rows).T


group_rho = _group_rho(_both)
# tmcl_no_adapt has the largest errors and the lowest returns in most groups: without it,
# is there still a link?
group_rho_without = _group_rho(_both[_both["method"] != "tmcl_no_adapt"])
display(
    Markdown(
        f"Rank correlation of test error and test return within each group, over the "
        f"{len(_both)} runs (and over the {int((_both['method'] != 'tmcl_no_adapt').sum())} "
        "without `tmcl_no_adapt`):"
    )
)
display(
    pd.concat({"all runs": group_rho, "without tmcl_no_adapt": group_rho_without}, axis=1).round(3)
)

# %% tags=["hide-input"]
_gdiff = group_cmp.pivot_table(index="metric", columns="baseline", values="mean_diff")
ria_ahead = [g for g in _groups if (_gdiff.loc[g] > 0).all()]
ria_behind = [g for g in _groups if (_gdiff.loc[g] < 0).all()]
_linked = group_rho[(group_rho["rho"] < 0) & (group_rho["p"] < 0.05)]
_linked_without = group_rho_without[
    (group_rho_without["rho"] < 0) & (group_rho_without["p"] < 0.05)
]


def _group_list(groups):
    """ "the group *X*", "the groups *X*; *Y*" or "no group"."""
    if not groups:
        return "no group"
    return ("the group " if len(groups) == 1 else "the groups ") + "; ".join(
        f"*{group_names[g]}*" for g in groups
    )


_neg, _neg_without = int((group_rho["rho"] < 0).sum()), int((group_rho_without["rho"] < 0).sum())
_same_sign = _neg == _neg_without == len(_groups)
display(
    Markdown(
        "Per shared seed (the paired differences of the figure, not the table's means over "
        "all of each method's seeds), RIA's mean difference of return is positive against "
        "every other "
        f"method in {_group_list(ria_ahead)}, and negative against every other method in "
        f"{_group_list(ria_behind)}. Within a group, the "
        f"rank correlation of error and return is negative in {_neg} of the {len(_groups)} "
        f"groups, and below 0 at p < 0.05 in {len(_linked)} ("
        + ", ".join(f"{r['rho']:+.2f}" for _, r in _linked.iterrows())
        + f"); without `tmcl_no_adapt`, negative in {_neg_without}, at p < 0.05 in "
        f"{len(_linked_without)}. "
        + (
            "So, group by group, runs with the better model tend to plan better here, which "
            "the run's mean error, dominated by the heaviest group, hid"
            + (" (its correlation above shows no link)" if error_return_p > 0.05 else "")
            + ". "
            if _same_sign
            else "So even group by group the link between model error and return is unclear. "
        )
        + "These are looks after the fact, not tests fixed before the runs: they say where to "
        "look next, and the verdicts above stand as read."
    )
)

# %% tags=["remove-cell"]
assert set(_gdiff.columns) == {p.baseline for p in RETURN_PAIRS}, _gdiff.columns
assert set(ria_ahead).isdisjoint(ria_behind)
# "orders of magnitude": the heaviest, shortest group's errors against the other groups'.
_heavy = "group_3"
assert group_names[_heavy] == "mass 1.6-1.8, length 0.2-0.4"
_others = err_by_group.drop(columns=group_names[_heavy]).max(axis=1)
assert (err_by_group[group_names[_heavy]] > 10 * _others).all()

# %% [markdown]
# How much of a run's return is the luck of its episodes? One model, planned twice, tells. The
# pilot's seed-0 `ria` run (chapter 6) and this table's seed-0 `ria` run trained alike, bit
# for bit, up to iteration 4 (their loss logs agree to the last digit; the curve points do not
# touch the training), so after iteration 4 they are one model. The pilot planned it in the 4
# curve settings with its curve's episodes, this run in the same settings with its final
# evaluation's episodes (other start states):

# %% tags=["hide-input"]
PILOT = Path("..") / "results" / "returns_pilot"


def _ria0(frame):
    """The rows of the pendulum's ria seed-0 run (RETURNS also holds HalfCheetah's)."""
    return frame[(frame["env"] == "pendulum") & (frame["method"] == "ria") & (frame["seed"] == 0)]


_pilot_log = _ria0(load_losses(PILOT))
_run_log = _ria0(load_losses(RETURNS)).reset_index(drop=True)
same_model = _pilot_log.iloc[: len(_run_log)].reset_index(drop=True).equals(_run_log)
_pilot_rows = read_iterations(run_dir_for(PILOT, "pendulum", "ria", 0))
_pilot_it4 = {int(k): v for k, v in _pilot_rows[4]["test_return"]["per_setting"].items()}
_final = _ria0(load_setting_returns(RETURNS)).set_index("setting")["test_return"]
twice = pd.DataFrame(
    {"pilot's episode": _pilot_it4, "this run's episode": {k: _final[k] for k in _pilot_it4}}
)
twice["difference"] = twice["pilot's episode"] - twice["this run's episode"]
display(twice.round(0))
episode_sd = float(twice["difference"].std(ddof=1) / np.sqrt(2))
# ddof=0, as the returns table's std (`returns_table`).
ria_seed_sd = float(returns_runs.loc[returns_runs["method"] == "ria", "test_return"].std(ddof=0))
say(
    f"same model: {same_model}; one episode's return varies by about {episode_sd:.0f} "
    f"(std) within a setting; a run's mean over its 16 episodes then carries about "
    f"{episode_sd / 4:.0f} of episode noise, over the paper's 160 (10 per setting) about "
    f"{episode_sd / np.sqrt(160):.0f}; the std of ria's run means over its seeds (ddof = 0, "
    f"as in the returns table): {ria_seed_sd:.0f}"
)

# %% tags=["remove-cell"]
assert same_model and len(twice) == 4
assert 230 <= episode_sd < 240, episode_sd  # "about 235", from 4 pairs
assert round(episode_sd / 4) == 59 and round(episode_sd / np.sqrt(160)) == 19  # the text
assert episode_sd / 4 < ria_seed_sd  # episode noise of a run's mean below the seed spread
assert (episode_sd / 4) ** 2 < 0.5 * ria_seed_sd**2  # "most of the spread is not the episodes"

# %% [markdown]
# The same model earned very different returns in two episodes of one setting (a swing-up
# that catches the pendulum early or late), by about 235 in standard deviation, a rough
# figure from 4 pairs. Averaged over a run's 16 episodes that is about 59 of noise in the
# run's mean, less than the spread of `ria`'s means over its seeds, and less than half of
# that spread in variance: most of what separates two seeds is the model, not the episodes.
# The paper's 10 episodes per setting would cut the episode part to about 19 and leave the
# rest; more seeds, not more episodes, are what narrows an interval here.

# %% [markdown]
# ### HalfCheetah
#
# The last lines of `results/returns.sh` run the same preset on HalfCheetah for `ria`, `cadm`
# and `pets`, at seeds 0-2 (about 54 minutes of one core a run, so 9 runs are about 8 hours of
# one core). How they are read was fixed, and committed, before the first of them landed: as
# for the pendulum's table, the difference RIA minus the other method per shared seed, with
# Holm's correction over the ranked pairs whose runs are stored (`ria − cadm` and `ria − pets`
# once all three methods have runs: a family of its own) and the verdict from the corrected
# interval; a pair at one shared seed has no interval. Few seeds make a wide interval. At two
# shared seeds the t interval has one degree of freedom: with both pairs stored, the pair with
# the smaller p is decided only when its mean difference exceeds 25.5 standard errors (Holm's
# first step), and the other, once that one is decided, beyond 12.7 (the raw 95% level). At
# three seeds the two steps need 6.2 and 4.3. The paper's returns (RIA 10,859, CaDM 5,877,
# PETS 1,721, after 20 iterations of 10 episodes) are printed beside ours for their order
# only: 5 iterations of 5 episodes end far below them. Where the order differs, the table of
# each method's test prediction error beside its return shows whether the method with the
# better model planned better, at the seeds stored.

# %% tags=["hide-input"]
HC_PLANNED = {"ria": 3, "cadm": 3, "pets": 3}  # the last lines of results/returns.sh
hc_seeds = hc_runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
say(
    f"HalfCheetah: {len(hc_runs)} of the {sum(HC_PLANNED.values())} planned runs stored"
    + (
        "; commits: "
        + ", ".join(c[:10] for c in sorted(hc_runs["commit"].unique()))
        + f"; clean tree: {bool(hc_runs['clean'].all())}; seeds per method: "
        + "; ".join(f"{m} {seeds}" for m, seeds in hc_seeds.items())
        if len(hc_runs)
        else ""
    )
)
# The planned runs not stored, by name: rerunning results/returns.sh makes only these.
_hc_owed = [
    f"{m} seed {s}" for m, n in HC_PLANNED.items() for s in range(n) if s not in hc_seeds.get(m, [])
]
say(
    "Planned and not stored: "
    + (
        ", ".join(_hc_owed) + f" (about {_hc_cost['protocol_minutes']:.0f} minutes of one core "
        "a run, projected; bash results/returns.sh makes only these)"
        if _hc_owed
        else "none"
    )
    + "."
)
hc_cmp = return_comparisons(hc_runs, "halfcheetah") if len(hc_runs) else pd.DataFrame()
if len(hc_runs):
    display(returns_table(hc_runs, "halfcheetah"))
    display(plot_return_curves(RETURNS, "halfcheetah"))
    plt.close("all")
    # Markdown, not say(): printed lines of one cell merge into one block above its tables.
    display(Markdown("Test return per test setting (mass, damping), mean over seeds:"))
    display(setting_returns_table(RETURNS, "halfcheetah").round(0))
    show_return_comparisons(hc_cmp)
    _hc_missing = [
        f"ria − {p.baseline}"
        for p in RETURN_PAIRS
        if p.baseline in HC_PLANNED and p.baseline not in set(hc_runs["method"])
    ]
    display(
        Markdown(
            "Pairs with no runs stored yet: " + (", ".join(_hc_missing) if _hc_missing else "none.")
        )
    )

# %% tags=["remove-cell"]
# The critical values the reading quotes, from the intervals the verdicts use: a sample whose
# mean has standard error 1 (at 2 and 3 seeds), its t interval at the raw 95% level and at the
# level Holm's first step gives the smaller p of two (the second step's is the raw level).
_first, _second = holm_levels([0.01, 0.02], 0.05)
assert np.isclose(_second, 0.95), _second
for _sample, (_raw, _holm) in {(-1.0, 1.0): (12.7, 25.5), (-1.0, 0.0, 1.0): (4.3, 6.2)}.items():
    _sample = np.array(_sample) * np.sqrt(len(_sample)) / np.std(_sample, ddof=1)  # se 1
    assert round(t_interval(_sample, 0.95)[1], 1) == _raw, _sample
    assert round(t_interval(_sample, float(_first))[1], 1) == _holm, _sample
if len(hc_runs):
    # "5 iterations of 5 episodes end far below them": every run below the paper's lowest.
    _lowest = min(paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in HC_PLANNED)
    assert (hc_runs["test_return"] < _lowest).all(), (hc_runs["test_return"], _lowest)
    assert hc_runs["commit"].nunique() == 1 and hc_runs["clean"].all()
    assert (hc_runs["scale"] == "returns").all() and hc_runs["test_return"].notna().all()
    assert set(hc_runs["method"]) <= set(HC_PLANNED), set(hc_runs["method"])
    # every run evaluated on all 16 test settings, one episode each
    _hc_settings_per_run = (
        load_setting_returns(RETURNS).query("env == 'halfcheetah'").groupby(["method", "seed"])
    )["setting"].nunique()
    assert (_hc_settings_per_run == 16).all(), _hc_settings_per_run

# %% tags=["hide-input"]
_hc_paper = {m: paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in HC_PLANNED}
hc_paper_order = sorted(_hc_paper, key=_hc_paper.get, reverse=True)
hc_order = list(hc_runs.groupby("method")["test_return"].mean().sort_values(ascending=False).index)
# The paper's order of the methods stored so far, to compare ours with.
_hc_paper_stored = [m for m in hc_paper_order if m in hc_order]
hc_complete = hc_runs.groupby("method")["seed"].nunique().to_dict() == HC_PLANNED
_hc_ranked = hc_cmp[(hc_cmp["paper_ranks"]) & (hc_cmp["n_seeds"] > 1)] if len(hc_cmp) else hc_cmp
_hc_decided = _hc_ranked[_hc_ranked["verdict"] != "undecided"] if len(hc_cmp) else hc_cmp
if len(hc_runs):
    hc_models = (
        hc_runs.groupby("method")[
            ["test_return", "pred_normalised_test_mean", "pred_normalised_test_median"]
        ]
        .mean()
        .rename(
            columns={
                "test_return": "test return, mean",
                "pred_normalised_test_mean": "test error (normalised), mean",
                "pred_normalised_test_median": "test error (normalised), median",
            }
        )
        .loc[hc_order]
    )
    display(hc_models.round(3))
    _best_mean = str(hc_models["test error (normalised), mean"].idxmin())
    _best_median = str(hc_models["test error (normalised), median"].idxmin())
    _n_seeds = hc_runs.groupby("method")["seed"].nunique()
    _not_run = [m for m in HC_PLANNED if m not in hc_order]
    _better_planned = _best_mean == _best_median == hc_order[0]
    # The decided pairs at 2 shared seeds, with RIA's difference at each: such a verdict rests
    # on the spread of two values, so the text shows them.
    _hc_by_seed = hc_runs.pivot_table(index="seed", columns="method", values="test_return")
    _hc_thin = {
        r["baseline"]: (_hc_by_seed["ria"] - _hc_by_seed[r["baseline"]]).dropna().tolist()
        for _, r in _hc_decided.iterrows()
        if r["n_seeds"] == 2
    }
    display(
        Markdown(
            "Mean test return here, highest first ("
            + ", ".join(
                f"`{m}` {_n_seeds[m]} seed" + ("s" if _n_seeds[m] > 1 else "") for m in hc_order
            )
            + ("; not run yet: " + ", ".join(f"`{m}`" for m in _not_run) if _not_run else "")
            + "): "
            + " > ".join(f"`{m}`" for m in hc_order)
            + "; the paper's: "
            + " > ".join(f"`{m}`" for m in hc_paper_order)
            + (". Over the methods stored, the" if _not_run else ". The")
            + (" two orders agree. " if hc_order == _hc_paper_stored else " two orders differ. ")
            + (
                f"Of the {len(_hc_ranked)} ranked pairs with an interval, "
                + (
                    f"{len(_hc_decided)} "
                    + ("is" if len(_hc_decided) == 1 else "are")
                    + " decided"
                    + ("" if hc_complete else " so far")
                    + " ("
                    + ", ".join(
                        f"ria − {r['baseline']}: {r['verdict']}" for _, r in _hc_decided.iterrows()
                    )
                    + ")"
                    if len(_hc_decided)
                    else "none is decided" + ("" if hc_complete else " so far")
                )
                + ". "
                + "".join(
                    f"ria − {b} is decided at 2 seeds, from differences of "
                    + " and ".join(f"{d:+.0f}" for d in _hc_thin[b])
                    + ": the interval is narrow, even at the 12.7 or 25.5 standard errors of 2 "
                    "seeds, because the two differences happen to lie close together, and its "
                    "95% rests wholly on the differences being normal, which two values cannot "
                    "check; a third seed is the test of it. "
                    for b in _hc_thin
                )
                if len(_hc_ranked)
                else "No ranked pair has two shared seeds yet, so none has an interval. "
            )
            + f"The lowest mean test error is `{_best_mean}`'s, the lowest median "
            + ("too" if _best_median == _best_mean else f"`{_best_median}`'s")
            + f", and the highest mean return `{hc_order[0]}`'s: "
            + (
                "the method with the better model planned best"
                if _better_planned
                else "the method with the better model did not plan best"
            )
            + (
                ", with one seed for "
                + _names([m for m in hc_order if _n_seeds[m] == 1])
                + ": an anecdote, not a finding. "
                if _n_seeds.min() == 1
                else f", at {_n_seeds.min()} or more seeds per method. "
            )
            + "(The table's figures are means over each method's seeds. HalfCheetah's mean error "
            "rests on its light test settings, as the re-run's HalfCheetah section above "
            "measured, so the median is the steadier of the two.)"
        )
    )

# %% tags=["remove-cell"]
# The paper's returns as the reading quotes them.
assert [round(_hc_paper[m]) for m in ("ria", "cadm", "pets")] == [10859, 5877, 1721], _hc_paper
# "Planned and not stored" names exactly the runs missing from the plan.
assert (not _hc_owed) == hc_complete, (_hc_owed, hc_complete)
assert len(_hc_owed) == sum(HC_PLANNED.values()) - len(hc_runs), _hc_owed
if len(hc_runs):
    assert hc_paper_order == ["ria", "cadm", "pets"], hc_paper_order  # "RIA above CaDM above PETS"
    assert set(_hc_decided["verdict"]) <= {"agrees", "contradicts"}, _hc_decided
    # "decided at 2 seeds, from differences of ...": two differences, whose mean is the table's,
    # and which lie close together (within a tenth of their mean's size).
    for _b, _d in _hc_thin.items():
        _row = _hc_decided[_hc_decided["baseline"] == _b].iloc[0]
        assert len(_d) == 2 and np.isclose(np.mean(_d), _row["mean_diff"]), (_b, _d, _row)
        assert abs(_d[0] - _d[1]) < 0.1 * abs(np.mean(_d)), (_b, _d)

# %% [markdown]
# ## The current scale, live
#
# The runs that chapters 5-7 trained at the current scale (`RIA_SCALE`), reloaded from the
# build's cache and evaluated by the same code.

# %%
live = []
for method in ("ria", "no_intervention", "true_label"):
    _, metrics = cached_run(Config.for_scale(method=method), evaluate=True, progress=False)
    live.append(
        {
            "method": method,
            "scale": metrics["scale"],
            "test return": metrics["test_return"]["mean"],
            "pred. error (test)": metrics["prediction_error"]["test"],
            "pred. error (train)": metrics["prediction_error"]["train"],
        }
    )
pd.DataFrame(live).set_index("method").round(4)

# %% tags=["remove-cell"]
# The returns of the current scale's models are measured here, live (section "Returns").
assert all(pd.notna(row["test return"]) for row in live), live

# %% [markdown]
# ## Exercises
#
# ### Exercise 1: the paper's improvement ratio
#
# Table 1 of the paper lists an "improvement ratio" of RIA over the best baseline. For
# pendulum, compute $(R_{\text{RIA}} - R_{\text{best}}) / |R_{\text{best}}|$ from
# `paper.TEST_RETURNS["pendulum"]`, where the best baseline is the highest of CaDM and TMCL.

# %%
ratio = None  # your code

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    p = paper.TEST_RETURNS["pendulum"]
    best = max(p["CaDM"], p["TMCL"])
    ratio = (p["RIA"] - best) / abs(best)

# %%
hint_1 = "(R_RIA - R_best) / |R_best|, with R_best the higher of CaDM and TMCL"
if check("ratio", ratio, 0.15, tol=0.005, hint=hint_1):
    print(f"improvement ratio: {ratio:.1%} (the paper prints 15.0%)")

# %% [markdown]
# ### Exercise 2: is the difference bigger than the spread?
#
# A difference of means means little unless it exceeds the spread over seeds. From the stored
# re-run (the rows of `balanced`, the run estimates, column `knn_train`), compute whether
# `ria`'s mean training-settings kNN accuracy exceeds `no_intervention`'s by more than the
# larger of their two standard deviations over seeds (pandas' `std`, with `ddof=1`; a crude
# check, which the paired intervals above refine). Set `clear_win` to True or False.

# %%
clear_win = "?"  # your code

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    knn = balanced.groupby("method")["knn_train"]
    means, stds = knn.mean(), knn.std()
    gap = means["ria"] - means["no_intervention"]
    clear_win = bool(gap > max(stds["ria"], stds["no_intervention"]))

# %%
_knn_train = balanced.groupby("method")["knn_train"]
_spread = max(_knn_train.std()["ria"], _knn_train.std()["no_intervention"])
expected_win = bool(_knn_train.mean()["ria"] - _knn_train.mean()["no_intervention"] > _spread)
hint_2 = "compare the gap of the two means with the larger of their two standard deviations"
if check("clear_win", clear_win, expected_win, hint=hint_2):
    print("ria beats no_intervention by more than the seed spread:", clear_win)

# %% [markdown]
# ## Summary
#
# - `ria sweep` produces the stored result tables; every run folder records its preset,
#   configuration, seed and code version, and a stopped sweep resumes where it left off.
# - The study (3,000 gradient steps, the paper's future segment $M = 5$) is read by rules fixed
#   before its runs: a kNN accuracy of the setting as the primary measure, K-means scores beside
#   it, one estimator per run, Holm-corrected verdicts, and checks that name a verdict fragile.
# - Its re-run at one commit holds every pendulum method (`ria`, `no_intervention`, CaDM and
#   TMCL at 10 seeds each, the ablations, the oracle and PETS at 5). RIA's lead over
#   `no_intervention` shows on the primary measure, on the test settings on every reading and
#   on the training settings (there fragile: not at the final step alone); over TMCL it shows
#   on all four clustering measures (two fragile); over CaDM nothing on the clustering is
#   shown, and CaDM predicts the test settings better than RIA (the paper's ranking reversed,
#   in most of the 16 test settings, the mean resting mostly on two of them; fragile).
# - The earlier study (one K-means fit at the final step, runs from many commits) read four of
#   these verdicts otherwise, and six of its ablation verdicts; the chapter says which and
#   why.


# %% tags=["hide-input"]
def _family_line(env):
    """One summary line on a MuJoCo family of the re-run: its seeds and corrected verdicts."""
    table = pd.concat([mujoco_answers[env], mujoco_ablations.get(env, pd.DataFrame())])
    decided = table[~table["verdict"].isin(["undecided"])]
    seeds = ", ".join(f"`{m}` {n}" for m, n in mujoco_seeds[env].items())
    what = (
        "none is decided"
        if decided.empty
        else f"{len(decided)} decided (" + pair_list(decided, table, MEASURED_NAMES) + ")"
    )
    ranked = int(table["paper_ranks"].sum())
    return (
        f"{env} (seeds: {seeds}): of its {len(table)} comparisons ({ranked} of pairs the paper "
        f"ranks, {len(table) - ranked} of the ablation), {what}"
    )


display(
    Markdown(
        "- On the two MuJoCo families the re-run "
        + (
            f"holds every planned run ({mujoco_planned_runs} per family)"
            if mujoco_complete
            else "holds "
            + " and ".join(f"{n} (on {env})" for env, n in mujoco_stored_runs.items())
            + f" of its {mujoco_planned_runs} planned runs per family"
        )
        + "; read as the pendulum's, after Holm's correction within each family: "
        + "; ".join(_family_line(env) for env in mujoco_rerun)
        + f". Of the earlier study's verdicts on the measures both read, {len(mujoco_changed)} "
        f"changed after the re-run's correction ({len(mujoco_changed_raw)} read raw against raw)"
        + (
            "; its one decided verdict on these families, `ria` below `no_intervention` on "
            "HalfCheetah's pooled ARI (a measure the re-run's verdicts leave out), is "
            f"{pooled_new_row['verdict']} in the re-run, read the same raw way"
            if pooled_new is not None and len(pooled_new)
            else ""
        )
        + "."
    )
)

# %% [markdown]
# - The future segment gives `no_intervention` most of what the intervention gives `ria`:
#   without the segment ($M = 1$) the intervention wins on all four clustering measures, with
#   it only on the kNN accuracy. The symmetric head, the dist loss and the true-label oracle
#   make no difference that five seeds show, but for the symmetric head's test-settings ARI.
# - Prediction errors are comparable only in their ordering, since the paper does not define
#   its metric; the paper's homogeneity column is unreliable and left out.
# - Returns (the paper's Table 1) are measured at the `returns` protocol of chapter 6, 5
#   iterations of Algorithm 1 rather than the paper's 20, and read by the rule fixed there;
#   the runs of `results/returns.sh` and their verdicts:

# %% tags=["hide-input"]
display(
    Markdown(
        "\n".join(
            [
                ("All the pendulum runs: " if _complete else "Pendulum runs stored so far: ")
                + "; ".join(f"{m}: {len(seeds)} seeds" for m, seeds in _per_method.items())
                + ".",
                *(
                    f"- RIA − {r['baseline']}: "
                    + RETURN_WORDS[_word(r)].format(baseline=r["baseline"], n=r["n_seeds"])
                    + "."
                    for _, r in return_cmp.iterrows()
                ),
            ]
        )
        + ("\n\nNot yet stored: " + ", ".join(missing_pairs) + "." if missing_pairs else "")
        + "\n\nOf the paper's own gaps, the corrected intervals exclude "
        + _gap_list(_excluded)
        + f"; `ria`'s mean return ranks {ria_rank} of {len(_order)} here."
        + "\n\nHalfCheetah returns runs (the returns table, apart from the study): "
        + f"{len(hc_runs)} of the {sum(HC_PLANNED.values())} planned runs are stored"
        + (
            " ("
            + ", ".join(f"`{m}` {len(seeds)}" for m, seeds in hc_seeds.items())
            + " seeds); mean return, highest first: "
            + " > ".join(f"`{m}`" for m in hc_order)
            + " (the paper: "
            + " > ".join(f"`{m}`" for m in hc_paper_order)
            + ")"
            if len(hc_runs)
            else ""
        )
        + "".join(
            f"; RIA − {r['baseline']}: "
            + RETURN_WORDS[_word(r)].format(baseline=r["baseline"], n=r["n_seeds"])
            for _, r in hc_cmp.iterrows()
        )
        + "."
    )
)

# %% [markdown]
# ## References
#
# - {cite:t}`guo2022relational`: Table 1; appendix tables of prediction errors and clustering.
# - {cite:t}`lee2020context` (CaDM).
# - {cite:t}`seo2020trajectory` (TMCL).
