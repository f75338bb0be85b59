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
#       jupytext_version: 1.19.7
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
# - how the paper's three tables (zero-shot test returns, test prediction error, clustering of
#   $\hat z$) compare with what this code measures on pendulum;
# - how to produce such a table yourself with one resumable command;
# - where ours and the paper's disagree, and why a disagreement is not automatically a failure
#   of either.
#
# **You need** chapters 5-7 (training, planning, cluster analysis).
#
# ## Where the numbers come from
#
# The stored results in `results/book/` were produced by this command (book scale, three seeds
# per method; every run folder holds its `config.json`, seed and code version):
#
# ```bash
# ria sweep --envs pendulum \
#     --methods ria,no_intervention,true_label,pets,cadm,tmcl,tmcl_no_adapt,ria_backward \
#     --seeds 0,1,2 --scale book --out results/book
# ```
#
# `ria sweep` skips runs that are already complete, so it can be stopped and resumed. The same
# command with `--scale paper` runs the paper's protocol (hours per run on a CPU). Below, the
# stored results are read as they are; the last section recomputes the current scale's numbers
# live from the cached runs of chapters 5-7.

# %%
# %matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from ria_core import Config, paper
from ria_core.methods import METHODS
from ria_core.results import load_results, mean_std_table, paired_difference, with_paper
from ria_core.runs import cached_run

RESULTS = Path("..") / "results" / "book"
df = load_results(RESULTS) if RESULTS.exists() else pd.DataFrame()
print(f"{len(df)} stored runs in {RESULTS}")
if not df.empty:
    print("scales:", sorted(df["scale"].unique()), "| methods:", sorted(df["method"].unique()))

# %% [markdown]
# ## The methods: one trainer, different switches
#
# Every method below is a `MethodSpec` of `ria_core.methods`: the same data pipeline, networks,
# optimiser, budget, seeds and planner, with parts of the model and terms of the loss switched
# on or off. That is what makes the comparison fair. ReBAL and GrBAL (meta-learning baselines
# whose numbers the paper copies from CaDM's paper) are not reimplemented here.

# %%
pd.DataFrame(
    [
        {
            "method": m.name,
            "context z": m.uses_context,
            "relation loss": m.relation,
            "dist loss": m.dist,
            "backward model": m.backward_weight,
            "heads": m.n_heads,
            "description": m.description,
        }
        for m in METHODS.values()
    ]
).set_index("method")

# %% [markdown]
# ## Zero-shot returns on the unseen test settings (the paper's Table 1)
#
# Mean return over the test episodes of a run, then mean and standard deviation over seeds.
# The paper's PETS, ReBAL and GrBAL numbers are copied by the paper from CaDM's paper; ReBAL
# and GrBAL are out of scope here. The paper's `true_label` and `tmcl_no_adapt` numbers appear
# only in its figures, so those cells are empty.

# %%
returns = with_paper(
    mean_std_table(df, "test_return", "pendulum", 1), paper.TEST_RETURNS["pendulum"]
)
returns

# %%
if not returns.empty:
    fig, ax = plt.subplots(figsize=(7, 3.2))
    order = returns.sort_values("mean").index
    ax.barh(order, returns.loc[order, "mean"], xerr=returns.loc[order, "std"], label="ours")
    ax.scatter(returns.loc[order, "paper"], order, color="k", marker="D", zorder=3, label="paper")
    ax.set_xlabel("test return (higher is better)")
    ax.legend(loc="lower right")
    ax.set_title("Pendulum, zero-shot on unseen settings")
    plt.show()

# %% [markdown]
# ## One-step prediction error on the test settings
#
# Our metric (chapter 5): the mean squared error, in raw observation space, of the
# ensemble-mean next-state prediction on held-out random-action transitions. The paper's
# appendix reports a "prediction error" without defining its space or data, so only the
# ordering of methods, not the scale, is comparable.

# %%
pred = with_paper(
    mean_std_table(df, "pred_error_test", "pendulum", 5), paper.PREDICTION_ERROR["pendulum"]
)
pred

# %% [markdown]
# ## Clustering of $\hat z$ (the paper's appendix table)
#
# K-means with as many clusters as environments, on contexts from the settings of
# `analysis_settings` (chapter 7), scored against the true environment. We show the adjusted
# Rand index (ARI) and the v-measure; the paper's homogeneity column holds only 0 or 1 and
# cannot be right, so it is left out.

# %%
clusters = {}
for metric in ("ari", "v_measure"):
    paper_values = {m: v[metric] for m, v in paper.CLUSTERING["pendulum"].items()}
    clusters[metric] = with_paper(
        mean_std_table(df, f"cluster_{metric}", "pendulum", 3), paper_values
    )
pd.concat(clusters, axis=1) if not df.empty else pd.DataFrame()

# %% [markdown]
# ## Does the backward model help RIA?
#
# The authors' released code trains a backward model $b(s', a, \hat z) \to s - s'$ beside $f$
# and averages its ACDE with the forward one before turning distances into the weights $w$
# (the paper does not mention it). `ria_backward` is exactly that; `ria` is the paper's
# description. Runs with the same seed collect in the same settings, so we compare them seed
# by seed: a positive return difference or a negative error difference favours the backward
# model.

# %%
for column in ("test_return", "pred_error_test", "cluster_ari"):
    diff = paired_difference(df, column, "pendulum", "ria_backward", "ria")
    if diff.empty:
        print(f"{column}: no seed with both runs stored")
        continue
    d = diff["difference"]
    print(
        f"{column:16s} ria_backward - ria per seed: {d.round(4).tolist()}  "
        f"mean {d.mean():+.4f}, std {d.std(ddof=0):.4f} over {len(d)} seeds"
    )

# %% [markdown]
# ## Where we disagree with the paper
#
# The stored tables above are at **book scale**, far shorter than the paper's protocol; the
# first lines below print both budgets from the library's presets. Then the gap for RIA, so the
# text never states a number the code did not produce.

# %%
for scale in ("book", "paper"):
    c = Config.for_scale(scale)
    print(
        f"{scale:>5}: {c.iterations} iterations x {c.episodes_per_iteration} episodes "
        f"(collect: {c.collect}), {c.epochs_per_iteration} epochs per iteration, "
        f"at most {c.max_steps_per_epoch or 'all'} steps per epoch"
    )
if not df.empty and "ria" in returns.index:
    ours, theirs = returns.loc["ria", "mean"], returns.loc["ria", "paper"]
    print(f"RIA test return: ours {ours:.1f} vs paper {theirs:.1f} ({ours - theirs:+.1f})")
if not df.empty and "cluster_ari" in df:
    ari = clusters["ari"]
    for method in ("ria", "no_intervention"):
        if method in ari.index:
            row = ari.loc[method]
            print(f"{method} ARI: ours {row['mean']:.3f} vs paper {row['paper']:.3f}")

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
p = paper.TEST_RETURNS["pendulum"]
best = max(p["CaDM"], p["TMCL"])
ratio = (p["RIA"] - best) / abs(best)

# %%
assert ratio is not None and abs(ratio - 0.15) < 0.005, ratio
print(f"improvement ratio: {ratio:.1%} (the paper prints 15.0%)")

# %% [markdown]
# ### Exercise 2: is the difference bigger than the spread?
#
# With three seeds per method, a difference of means means little unless it exceeds the
# spread. Compute, from the stored `returns` table, whether RIA's mean return exceeds
# `no_intervention`'s by more than the larger of their two standard deviations (a crude but
# honest check). Set `clear_win` to True or False (or to None when the table is empty).

# %%
clear_win = "?"  # your code

# %% tags=["hide-cell"]
if {"ria", "no_intervention"} <= set(returns.index):
    gap = returns.loc["ria", "mean"] - returns.loc["no_intervention", "mean"]
    clear_win = bool(gap > max(returns.loc["ria", "std"], returns.loc["no_intervention", "std"]))
else:
    clear_win = None

# %%
assert clear_win in (True, False, None)
print("RIA beats no_intervention by more than the seed spread:", clear_win)

# %% [markdown]
# ## Summary
#
# - `ria sweep` produces the stored result tables; every run folder records its configuration,
#   seed and code version, and a stopped sweep resumes where it left off.
# - The tables put our pendulum numbers beside the paper's. At book scale our runs are far
#   shorter than the paper's protocol; the printed gaps above are what that costs.
# - Prediction errors are comparable only in their ordering, since the paper does not define
#   its metric; the paper's homogeneity column is unreliable and left out.
#
# ## References
#
# - Guo, Gong, Tao. *A Relational Intervention Approach for Unsupervised Dynamics
#   Generalization in Model-Based Reinforcement Learning.* ICLR 2022 (Table 1; appendix
#   tables of prediction errors and clustering).
# - Lee et al. *Context-aware Dynamics Model for Generalization in Model-Based RL.* ICML 2020.
# - Seo et al. *Trajectory-wise Multiple Choice Learning for Dynamics Generalization in RL.*
#   NeurIPS 2020.
