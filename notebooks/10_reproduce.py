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
# # Reproduce a result
#
# This chapter remakes one cell of the study on your own machine: the pendulum, `ria` against
# its no-intervention ablation, 10 seeds each. It gives the two commands, how long they take on
# a 2-core machine without a GPU, and the numbers you should get, with intervals. Nothing is
# trained while the book builds: the page reads the stored runs of `results/study/`, made by
# the same commands.

# %% tags=["hide-input"]
import json
from pathlib import Path

import numpy as np
from IPython.display import Markdown, display
from scipy import stats

from ria_core import (
    ESTIMATE_POINTS,
    MEASURED,
    MEASURED_NAMES,
    Config,
    Pair,
    chapter_card,
    check,
    check_form,
    load_estimates,
    load_results,
    load_robustness,
    measured_table,
    paired_comparisons,
    solutions_enabled,
)

STUDY = Path("..") / "results" / "study"
CELL = ("ria", "no_intervention")
PAIR = Pair(*CELL, True)
ENV = "pendulum"
runs = load_results(STUDY)
runs = runs[(runs["env"] == ENV) & runs["method"].isin(CELL)]
estimates = load_estimates(STUDY)
estimates = estimates[(estimates["env"] == ENV) & estimates["method"].isin(CELL)]
seeds = sorted(set(estimates["seed"]))

# %% tags=["remove-input"]
chapter_card("10_reproduce")

# %% [markdown]
# **Core:** this chapter is for researchers and extenders, and optional on the main path. If
# you read it, "The commands" and "The numbers you should get" are its core; the timing and
# "On another machine" can wait.
#
# **You need** a clone of this repository with `make install` (see Getting started), and
# the research record (R1) for what the measures mean.
#
# ## The commands
#
# One command trains and measures the twenty runs (two methods, ten seeds), two at a time. It
# is resumable: stop it when you like and run it again, and it does only what is missing. A
# second command reads the runs back:
#
# ```bash
# .venv/bin/ria sweep --scale study --envs pendulum --methods ria,no_intervention \
#     --seeds 0,1,2,3,4,5,6,7,8,9 --jobs 2 --out runs/reproduce
# .venv/bin/ria report runs/reproduce
# ```
#
# `--scale study` is the study's preset: the paper's networks, losses, $\beta$, batch and
# future segment, random-action data, and no planner. It also fixes the measurement that
# the research record (R1) set before its runs: held-out episodes, kNN accuracy, K-means with 50 restarts,
# balanced prediction errors. The preset, from the library:

# %% tags=["hide-input"]
cfg = Config.for_scale("study", env=ENV)
print(
    f"{cfg.gradient_steps(200):,} gradient steps, batch {cfg.batch_size}, beta {cfg.beta}, "
    f"M = {cfg.future_length}, measurement {cfg.measurement!r}, threads {cfg.threads}"
)

# %% tags=["remove-cell"]
assert cfg.measurement == "balanced" and cfg.threads == 1 and cfg.future_length == 5
assert not cfg.eval_returns  # "no planner"
assert cfg.kmeans_restarts == 50 and cfg.collect == "random"

# %% [markdown]
# :::{admonition} Checking stored runs instead
# :class: dropdown
# To check stored runs rather than remake the cell, rerun a sample of them at the current code.
# The command compares every figure of their `metrics.json` and `analysis.json`, one by one.
# Each rerun takes as long as one run; `--record FILE` also stores what it found:
#
# ```bash
# .venv/bin/ria verify results/study --sample 3
# ```
# :::
#
# ## How long it takes
#
# The stored runs' own training times say little: they shared the cores with other work. One
# run of each method was timed on an otherwise idle 2-core machine, both at once, as `--jobs 2`
# runs them (one thread each).
#
# :::{admonition} The timing command
# :class: dropdown
# ```bash
# python bench/study_run.py --method ria & python bench/study_run.py --method no_intervention; wait
# ```
# :::

# %% tags=["hide-input"]
BENCH = Path("..") / "bench" / "results"
bench = {m: json.loads((BENCH / f"study_run-pendulum-{m}.json").read_text()) for m in CELL}
for m, b in bench.items():
    print(
        f"{m}: {b['seconds']['total'] / 60:.1f} minutes "
        f"({b['processor']}, {b['threads']} thread, {b['date']})"
    )
total = 10 * max(b["seconds"]["total"] for b in bench.values()) / 60
print(f"the 20 runs, two at a time: about {total:.0f} minutes")

# %% tags=["remove-cell"]
assert all(b["threads"] == 1 and b["measurement"] == "balanced" for b in bench.values())
# "the stored runs' own training times say little": they took far longer than on a free machine.
_bench_train = {
    m: b["seconds"]["train (incl. collection and learning-curve probes)"] for m, b in bench.items()
}
_stored_train = runs.groupby("method")["train_seconds"].median()
assert all(_stored_train[m] > 1.5 * _bench_train[m] for m in CELL), (_stored_train, _bench_train)
assert all(b["gradient_steps"] == cfg.gradient_steps(200) for b in bench.values())

# %% [markdown]
# On a machine of this kind, the cell takes about the time printed above. A laptop with more
# cores can run more at once (`--jobs`) without changing a number, since each run keeps its
# one thread. Each run's value is read as the study reads it: the mean of a measure over the
# last three points of the run's learning curve.
#
# ## The numbers you should get
#
# Mean ± standard deviation over the ten seeds of each method:

# %% tags=["hide-input"]
table = measured_table(estimates, ENV)
display(table)
chance = runs.groupby("method")[["chance_train", "chance_test"]].first().iloc[0]
print(
    f"chance level of the kNN accuracy: {chance['chance_train']:.3f} on the training settings, "
    f"{chance['chance_test']:.3f} on the test settings"
)

# %% tags=["remove-cell"]
assert ESTIMATE_POINTS == 3
assert seeds == list(range(10)), seeds
assert (estimates.groupby("method")["seed"].nunique() == 10).all()
# "far above chance" below
assert (estimates["knn_train"] > 4 * chance["chance_train"]).all()
assert (estimates["knn_test"] > 4 * chance["chance_test"]).all()

# %% [markdown]
# Both methods name the setting from its context far above chance. The difference that
# matters is paired. Runs of one seed share their data, so each seed gives one difference,
# `ria` minus `no_intervention`. The table gives its mean and the raw 95% Student-t interval.
# It also gives the interval widened by Holm's correction over the five measures of this cell.
#
# :::{admonition} The study's family of comparisons
# :class: dropdown
# The research record (R1) fixes a family of fifteen comparisons: these five measures for each of three
# pairs, against `no_intervention`, CaDM and TMCL. Its Holm intervals are therefore wider than
# this cell's.
# :::

# %% tags=["hide-input"]
cell = paired_comparisons(estimates, ENV, pairs=(PAIR,), metrics=MEASURED)
shown = cell.assign(
    measure=cell["metric"].map(MEASURED_NAMES),
    mean=cell["mean_diff"].map("{:+.3g}".format),
    raw=[f"[{a:+.3g}, {b:+.3g}]" for a, b in zip(cell["ci_low"], cell["ci_high"], strict=True)],
    holm=[
        f"[{a:+.3g}, {b:+.3g}]"
        for a, b in zip(cell["ci_low_corrected"], cell["ci_high_corrected"], strict=True)
    ],
).set_index("measure")[["n_seeds", "mean", "raw", "holm", "verdict"]]
display(shown.rename(columns={"raw": "95% interval", "holm": "Holm interval"}))

WORDS = {
    "agrees": "`ria` is better, as the paper says",
    "contradicts": "`no_intervention` is better, against the paper",
    "undecided": "not shown at ten seeds (the corrected interval contains 0)",
}
display(
    Markdown(
        "\n".join(
            f"- {MEASURED_NAMES[r['metric']]}: {WORDS[r['verdict']]}." for _, r in cell.iterrows()
        )
    )
)

# %% [markdown]
# A verdict is only as good as its reading. The research record (R2) reads each one again: at the final step,
# at a neighbouring step, with the K-means refitted, and after a rerun with other float
# rounding (`ria report results/study --robustness`). A verdict that changes under one of them
# is called **fragile**. Of this cell's verdicts:

# %% tags=["hide-input"]
robust = load_robustness(STUDY, ENV)
robust = robust[(robust["method"] == CELL[0]) & (robust["baseline"] == CELL[1])]
fragile_here = [MEASURED_NAMES[m] for m in robust.loc[robust["fragile"], "metric"]]
print("fragile:", ", ".join(fragile_here) if fragile_here else "none")

# %% tags=["remove-cell"]
assert fragile_here == [MEASURED_NAMES["knn_train"]], fragile_here  # the next sentence
_test = robust[robust["metric"] == "knn_test"].iloc[0]
assert not _test["fragile"] and _test["estimate"] == "agrees", _test

# %% [markdown]
# So the lead on the training settings' kNN accuracy holds on the study's estimator, but not
# under every other reading. The lead on the test settings holds under all of them. A
# reproduction may well find the first "undecided".

# %% tags=["remove-cell"]
assert len(cell) == 5 and (cell["n_seeds"] == 10).all(), cell
assert (cell["ci_low_corrected"] <= cell["ci_low"]).all()
assert (cell["ci_high_corrected"] >= cell["ci_high"]).all()
assert cell["unpaired_seeds"].map(len).eq(0).all()  # every seed trained both on one dataset

# %% [markdown]
# ## On another machine
#
# Float sums are not associative. Another kind of CPU, or another thread count, rounds
# differently, and a model trained there follows another path from the same seed. Expect each
# of your runs to differ from the stored one in its later digits, and often more: training
# amplifies small differences. Compare the verdicts, not the digits. `ria verify --threads 2`
# measures that drift on your own machine, by rerunning stored configs with another thread
# count.
#
# ## Exercises
#
# **Exercise 1.** Compute the paired difference by hand. `estimates` has one row per method and
# seed. For the test settings' kNN accuracy (column `knn_test`), take `ria` minus
# `no_intervention` seed by seed, and store the ten differences, in seed order, in `answer_1`
# (an array of shape (10,)).

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    _by_seed = estimates.pivot(index="seed", columns="method", values="knn_test").sort_index()
    answer_1 = (_by_seed["ria"] - _by_seed["no_intervention"]).to_numpy()

# %%
check_form("answer_1", answer_1, kind="array", shape=(10,), low=-1, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
_row = cell[cell["metric"] == "knn_test"].iloc[0]
expected_1 = (
    estimates[estimates["method"] == "ria"].sort_values("seed")["knn_test"].to_numpy()
    - estimates[estimates["method"] == "no_intervention"].sort_values("seed")["knn_test"].to_numpy()
)
assert abs(expected_1.mean() - _row["mean_diff"]) < 1e-9  # the table's mean is this mean
check("answer_1", answer_1, expected_1, tol=1e-9, hint="one difference per seed, sorted by seed")

# %% [markdown]
# **Exercise 2.** From your ten differences, compute the raw 95% Student-t interval of their
# mean: $\bar d \pm t_{0.975,\,n-1}\, s / \sqrt{n}$, with $s$ the sample standard deviation
# (`ddof=1`) and $t$ from `scipy.stats.t.ppf`. Store `(low, high)` in `answer_2`, an array of
# shape (2,). Does it agree with the table's "95% interval" of that row?

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    _d = np.asarray(answer_1, dtype=float)
    _half = stats.t.ppf(0.975, _d.size - 1) * _d.std(ddof=1) / np.sqrt(_d.size)
    answer_2 = np.array([_d.mean() - _half, _d.mean() + _half])

# %%
check_form("answer_2", answer_2, kind="array", shape=(2,))

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_2 = np.array([_row["ci_low"], _row["ci_high"]])
check("answer_2", answer_2, expected_2, tol=1e-9, hint="t with n - 1 = 9 degrees of freedom")

# %% [markdown]
# **Question 3 (interpretation).** Your reproduction on a laptop finds the training settings'
# kNN lead "undecided", while the stored study says `ria` is better. Does your run contradict
# the study? What would you report, and what would make you doubt the stored result? Answer in
# two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# No. The study's own robustness readings already call that verdict fragile: it holds on the
# study's estimator but changes under another reading. The lead on the test settings is not
# fragile. A laptop rounds floats differently, so its runs follow other paths; an "undecided"
# there is within what the study itself shows. I would report my paired intervals beside the
# stored ones, and I would doubt the stored result only if a robust verdict (the test settings'
# lead) flipped, or my interval excluded the stored mean difference.
#
# *Grading:* full credit says the training lead is fragile in the study itself (so "undecided"
# is no contradiction), and that verdicts, not digits, are compared; half credit for only one.
# :::

# %% [markdown]
# ## Summary
#
# - `ria sweep --scale study ...` and `ria report` remake one cell of the study; the sweep is
#   resumable and keeps one thread per run.
# - Each seed gives one paired difference; the cell's verdict reads its Holm-corrected
#   interval.
# - Another machine rounds differently: compare verdicts, and their robustness, not digits.
