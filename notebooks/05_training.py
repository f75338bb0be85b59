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
# # Training: Algorithm 1 on the pendulum
#
# **You will learn**
#
# - the paper's training procedure (Algorithm 1 of its appendix), line by line, next to the
#   library's `ria_core.experiment.training.train`;
# - which fields of `Config` set the size of a run, how far this book's scale is from the
#   paper's protocol, and how the study's budget was chosen from measured learning curves;
# - the future segment of Algorithm 1: one context must predict the next $M$ transitions;
# - how a mini-batch is built so that every sample has *positives*: several samples per
#   trajectory;
# - which loss term sends gradient to which network (encoder, dynamics model, relational head,
#   backward model) in every method, measured with autograd;
# - what a relation loss should be compared with: its base rate, the loss of a head that
#   ignores the contexts;
# - how RIA, its ablation without the intervention, and the true-label oracle compare after
#   training: loss curves, one-step prediction errors and open-loop error curves, on the train
#   settings and on unseen test settings.
#
# **You need** the losses of the previous chapters: the prediction loss (eq. 1), the relation
# loss (eq. 2), the ACDE distance (eq. 5) and the intervention relation loss (eq. 6), and the
# pendulum family of chapter 1.

# %% tags=["hide-input"]
# %matplotlib inline
import dataclasses
import inspect
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import Markdown, display

from ria_core import (
    PREDICTION_ERROR,
    STUDY_EPOCHS,
    Config,
    SegmentSampler,
    cached_run,
    check,
    compute_losses,
    current_scale,
    get_family,
    get_method,
    gradient_flow,
    heldout_data,
    load_losses,
    method_colors,
    open_loop_errors,
    pick_settings,
    plot_gradient_flow,
    prediction_error,
    relation_base_rates,
    solutions_enabled,
)

SCALE = current_scale()
METHODS = ("ria", "no_intervention", "true_label")
COLOURS = method_colors(METHODS)  # the book's one colour per method, in every figure
cfg = Config.for_scale()  # this build's preset: RIA on the pendulum, seed 0
paper_cfg = Config.for_scale("paper")  # the paper's protocol, for comparison only
study_cfg = Config.for_scale("study")  # the stored study of chapter 8
spec = get_family(cfg.env)
print("scale:", SCALE, "| env:", cfg.env, "| method:", cfg.method, "| seed:", cfg.seed)

# %% [markdown]
# ## Algorithm 1
#
# The paper {cite:p}`guo2022relational` trains its three learnable functions, the relational
# encoder $g(\cdot; \phi)$, the dynamics model $\hat f(\cdot; \theta)$ and the
# {term}`relational head` $h(\cdot; \varphi)$, by
# alternating data collection and model fitting. Its appendix writes (notation slightly
# tidied):
#
# > **Algorithm 1** *The training procedure of the relational intervention approach*
# >
# > initialise $\phi$, $\theta$, $\varphi$; dataset $\mathcal{B} \gets \emptyset$ \
# > **for** each iteration **do** \
# > $\quad$ sample environments $\mathcal{M}^i$ from the training environments
# > $\{\mathcal{M}^{tr}_i\}_{i=0}^{K}$ $\qquad$ *(collecting data)* \
# > $\quad$ **for** $t = 1$ **to** TaskHorizon **do** \
# > $\qquad$ estimate the context $\hat z^i_{t-k:t-1} = g(\tau^i_{t-k:t-1}; \phi)$ \
# > $\qquad$ collect $(s_t, a_t, s_{t+1}, r_t, \tau^i_{t-k:t-1})$ from $\mathcal{M}^i$ with the
# > dynamics model $\theta$ (MPC) \
# > $\qquad$ $\mathcal{B} \gets \mathcal{B} \cup \{(s_t, a_t, s_{t+1}, r_t,
# > \tau^i_{t-k:t-1})\}$ \
# > $\quad$ **for** each dynamics training iteration **do** $\qquad$ *(update $\phi$,
# > $\theta$, $\varphi$)* \
# > $\qquad$ sample a batch of $B$ segments from $\mathcal{B}$ \
# > $\qquad$ contexts $\hat z = g(\tau; \phi)$ for every segment \
# > $\qquad$ similarities $w$ of every pair of contexts (the intervention, eq. 5) \
# > $\qquad$ $\mathcal{L}^{tot} = \mathcal{L}^{pred}_{\phi,\theta} +
# > \mathcal{L}^{i\text{-}relation}_{\phi,\varphi} + \mathcal{L}^{dist}_{\phi,\theta}$ \
# > $\qquad$ $\theta, \phi, \varphi \gets \theta, \phi, \varphi - \nabla \frac{1}{B}
# > \mathcal{L}^{tot}$ (Adam)
#
# The three loss terms are the ones derived in the previous chapters: the Gaussian negative
# log-likelihood of the next state {cite:p}`chua2018deep`, averaged over the $B$ samples of a
# mini-batch (the paper writes $N$ for the batch size in eqs. 1, 2, 5 and 6; this book writes $B$),
#
# $$
# \mathcal{L}^{pred}_{\theta,\phi} = -\frac{1}{B} \sum_{i=1}^{B}
#   \log \hat f\big(s^i_{t+1} \mid s^i_t, a^i_t, g(\tau^i_{t-k:t-1}; \phi); \theta\big),
# \tag{1}
# $$
#
# the intervention relation loss, a binary cross-entropy whose target for a pair from different
# trajectories is the causal-effect similarity $w^{i,j} = \exp(-d^{i,j} / \beta)$,
#
# \begin{align*}
# \mathcal{L}^{i\text{-}relation}_{\varphi,\phi}
#   &= -\frac{1}{B(B-1)} \sum_{i,j}
#   \Big[\big(y^{i,j} + (1 - y^{i,j}) w^{i,j}\big) \log h([\hat z^i, \hat z^j]) \\
#   &\qquad + (1 - y^{i,j})(1 - w^{i,j}) \log\big(1 - h([\hat z^i, \hat z^j])\big)\Big], \tag{6}
# \end{align*}
#
# with $d^{i,j} = \mathrm{ACDE}_{\hat z^i, \hat z^j}$ of eq. 5, and the dist loss, the mean
# $\mathrm{ACDE}$ between contexts of the *same* trajectory, which pulls them to the same causal
# effect.
#
# `ria_core.experiment.training.train(config)` is this loop. Each line has its counterpart:
#
# - *sample environments, collect with the model*: `collect(cfg.env, "train",
#   cfg.episodes_per_iteration, policy, ...)`, one freshly drawn train setting per episode;
#   random actions in iteration 0, then the MPC agent `make_agent(model, ...)`, unless
#   `cfg.collect == "random"`;
# - *$\mathcal{B} \gets \mathcal{B} \cup \dots$*: `dataset.add(new)`, then the input, target
#   and history normalisers are refitted on all data so far;
# - *each dynamics training iteration*: `cfg.epochs_per_iteration` epochs over all data so far,
#   each at most `cfg.max_steps_per_epoch` gradient steps;
# - *sample a batch*: `SegmentSampler` draws `cfg.segments_per_trajectory` samples from each of
#   `cfg.batch_size / cfg.segments_per_trajectory` trajectories (next section);
# - *contexts, $w$, $\mathcal{L}^{tot}$*: `compute_losses(model, batch, method, cfg)`;
# - *update*: one Adam step on `terms["total"]`, learning rate `cfg.lr`.
#
# The same trainer runs every method: `ria_core.method.methods` only switches loss terms on and off.
# `no_intervention` replaces eq. 6 by eq. 2 (positives = same trajectory, all other pairs
# negative) and has no dist loss; `true_label` uses eq. 2 and the dist loss with the *true*
# environment ids as labels: an oracle that the unsupervised methods cannot have.

# %%
for name in METHODS:
    m = get_method(name)
    print(f"{name:16s} relation: {m.relation:12s} dist: {m.dist}")
    print(f"    {m.description}")

# %% [markdown]
# ## The configuration: this book versus the paper
#
# `Config.for_scale()` returns the preset of the scale named by `RIA_SCALE`. The fields below
# decide how much data a run sees and how long it trains; the paper's column is the `paper`
# preset, built from the paper's appendix and the authors' released code.

# %%
FIELDS = [
    ("iterations", "outer iterations"),
    ("episodes_per_iteration", "episodes collected per iteration"),
    ("collect", "collection policy after iteration 0"),
    ("epochs_per_iteration", "training epochs per iteration"),
    ("max_steps_per_epoch", "cap on gradient steps per epoch"),
    ("batch_size", "samples per gradient step B"),
    ("segments_per_trajectory", "samples per trajectory in a batch n_seg"),
    ("future_length", "future segment M: transitions each context predicts"),
    ("steps_per_epoch", "fixed gradient steps per epoch (None: one pass)"),
    ("lr", "Adam learning rate"),
    ("beta", "similarity temperature beta"),
    ("acde_states", "states in the ACDE (None: whole batch)"),
    ("acde_members", "ensemble members in the ACDE (None: all)"),
    ("model.history_len", "history length k"),
    ("model.z_dim", "context dimension D_z"),
    ("model.ensemble_size", "ensemble members E"),
    ("model.hidden_dim", "width of f"),
    ("model.n_hidden", "hidden layers of f"),
    ("planner.horizon", "MPC horizon H"),
    ("planner.particles", "particles per candidate"),
    ("planner.cem.population", "CEM candidates n_cand"),
    ("planner.cem.iterations", "CEM iterations"),
]


def field_value(config, dotted):
    """The value of ``config.a.b`` for ``dotted = "a.b"``."""
    value = config
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


config_table = pd.DataFrame(
    {
        "meaning": [meaning for _, meaning in FIELDS],
        f"this build ({SCALE})": [str(field_value(cfg, f)) for f, _ in FIELDS],
        "study": [str(field_value(study_cfg, f)) for f, _ in FIELDS],
        "paper": [str(field_value(paper_cfg, f)) for f, _ in FIELDS],
    },
    index=[f for f, _ in FIELDS],
)
config_table

# %% [markdown]
# The total amount of data and of optimisation follows from these numbers. An epoch is one
# pass over the data so far ($|\mathcal{B}| / B$ steps), so with no cap the number of steps
# per epoch grows with every iteration. `Config.gradient_steps(episode_length)` adds them up
# (chapter 7 and `bench/paper_run.py` use the same method).


# %%
def transitions(config):
    """Transitions a run of ``config`` collects, every episode lasting its full length."""
    return config.iterations * config.episodes_per_iteration * spec.episode_length


ours_data, ours_steps = transitions(cfg), cfg.gradient_steps(spec.episode_length)
paper_data, paper_steps = transitions(paper_cfg), paper_cfg.gradient_steps(spec.episode_length)
print(f"this build: {ours_data:7d} transitions, {ours_steps:6d} gradient steps")
print(f"paper:      {paper_data:7d} transitions, {paper_steps:6d} gradient steps")
print(f"ratio:      {paper_data / ours_data:7.1f} x data, {paper_steps / ours_steps:6.1f} x steps")

# %% [markdown]
# :::{important}
# The book's runs are small on purpose: the whole book, all chapters and all trained models,
# must build in minutes on a laptop. They show that the pipeline works and how the quantities
# behave, not the paper's numbers. Two differences matter beyond size. At book scale the
# collection stays random (`collect` above) instead of MPC, so the data never contain the
# swing-up-and-balance states that a good controller visits; and the ACDE is an unbiased
# estimate from a subset of states and one ensemble member per step (`acde_states`,
# `acde_members`), which is cheaper but noisier than the full average.
# :::

# %% [markdown]
# ## How long to train: the learning curves behind the study's budget
#
# The book's runs are short, and the paper's take hours. For chapter 8's study we need runs
# long enough that what they show is no longer changing, and no longer. We measured it: two
# pilot pendulum runs (`ria` and `ria_symmetric`, the study preset run for twice its budget)
# recorded a learning curve: the k-means ARI (the adjusted Rand index of a k-means clustering
# with as many clusters as settings: 1 when the clusters are the settings, about 0 by chance;
# chapter 7 defines it) of the contexts of the training settings, and the one-step prediction
# error on the unseen test settings, after every few epochs. Made by
# `python bench/study_budget.py --methods ria,ria_symmetric --jobs 2` and stored in
# `bench/results/study_budget.json`:

# %%
pilot = json.loads((Path("..") / "bench" / "results" / "study_budget.json").read_text())
budget_steps = STUDY_EPOCHS * study_cfg.steps_per_epoch
PANELS = {
    "ari_train": "ARI, training settings",
    "ari_both": "ARI, training and test settings pooled",
    "pred_error_test": "test prediction error",
}
pilot_curves = {run["method"]: pd.DataFrame(run["curve"]) for run in pilot["runs"]}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), layout="constrained")
for method, curve in pilot_curves.items():
    colour = method_colors([method])[method]
    for ax, column in zip(axes, PANELS, strict=True):
        ax.plot(curve["steps"], curve[column], marker=".", color=colour, label=method)
for ax, title in zip(axes, PANELS.values(), strict=True):
    ax.axvline(budget_steps, color="grey", ls="--", lw=0.8, label="_budget")
    ax.set(title=title, xlabel="gradient steps")
axes[2].set_yscale("log")
axes[0].legend()
plt.show()
changes, lines = {}, []
for method, curve in pilot_curves.items():
    at = curve[curve["steps"] <= budget_steps + 100].iloc[-1]  # the point at the budget
    before = curve[curve["steps"] < at["steps"]]
    later = curve[curve["steps"] > at["steps"]]
    # The largest fall of the training-settings ARI from one point to the next, before the budget.
    falls = -before["ari_train"].diff()
    dip = int(falls.idxmax())
    changes[method] = {
        "steps of the point read at the budget (the last within 100 past it)": int(at["steps"]),
        "last step": int(curve["steps"].iloc[-1]),
        "ARI at step 0": float(curve["ari_train"].iloc[0]),
        "ARI at the first point": float(curve["ari_train"].iloc[1]),
        "largest fall of the ARI before the budget": float(falls.max()),
        "ARI at the budget": float(at["ari_train"]),
        "largest later change in ARI": float((later["ari_train"] - at["ari_train"]).abs().max()),
        "largest later change in pooled ARI": float(
            (later["ari_both"] - at["ari_both"]).abs().max()
        ),
        "largest later change in test error (relative)": float(
            ((later["pred_error_test"] - at["pred_error_test"]) / at["pred_error_test"]).abs().max()
        ),
    }
    c = changes[method]
    if c["largest fall of the ARI before the budget"] > 0.1:
        fall = (
            f"before the budget it falls once by {falls.max():.2f},"
            f" to {curve['ari_train'][dip]:.2f} at {int(curve['steps'][dip]):,} steps, and is at"
            f" {curve['ari_train'][dip + 1]:.2f} again at the next point"
        )
    else:
        fall = "before the budget it never falls by more than 0.1 from one point to the next"
    peak = before["ari_both"].idxmax()
    lines.append(
        f"- `{method}`: the training-settings ARI goes from {c['ARI at step 0']:.2f} at step 0 to "
        f"{c['ARI at the first point']:.2f} at {int(curve['steps'][1]):,} steps; {fall}. The "
        f"pooled ARI is highest before the budget at {int(curve['steps'][peak]):,} steps "
        f"({curve['ari_both'][peak]:.2f}) and is {at['ari_both']:.2f} at the budget. From the "
        f"budget to {c['last step']:,} steps no ARI moves by more than "
        f"{max(c['largest later change in ARI'], c['largest later change in pooled ARI']):.2f} "
        f"and the test error by no more than "
        f"{c['largest later change in test error (relative)']:.0%}."
    )
display(Markdown("\n".join(lines)))
pd.DataFrame(changes).round(3)

# %% tags=["remove-cell"]
# The paragraph below: 2% of the paper's gradient steps, 40 episodes, 8,000 transitions.
study_share = budget_steps / paper_steps
assert 0.015 < study_share < 0.025, study_share
assert study_cfg.gradient_steps(spec.episode_length) == budget_steps
assert transitions(study_cfg) == 8000 and study_cfg.episodes_per_iteration == 40
assert study_cfg.collect == "random"
for method, c in changes.items():
    curve = pilot_curves[method]
    # "Most of the change in the first point after the start": ARI from below 0.1 to above 0.5,
    # the test error to less than a fifth.
    assert c["ARI at step 0"] < 0.1 < 0.5 < c["ARI at the first point"], (method, c)
    assert curve["pred_error_test"].iloc[1] < 0.2 * curve["pred_error_test"].iloc[0], method
    # "Not flat before the budget": some curve moves by more than 0.05 between points there.
    # "After the dashed line": within 0.05 (both ARIs) and 15% (test error) up to twice it.
    assert c["largest later change in ARI"] < 0.05, (method, c)
    assert c["largest later change in pooled ARI"] < 0.05, (method, c)
    assert c["largest later change in test error (relative)"] < 0.15, (method, c)
    assert c["last step"] >= 2 * budget_steps, (method, c)
_moves_before = [
    (
        pilot_curves[m]
        .loc[
            pilot_curves[m]["steps"]
            < c["steps of the point read at the budget (the last within 100 past it)"],
            col,
        ]
        .iloc[1:]
    )
    .diff()
    .abs()
    .max()
    for m, c in changes.items()
    for col in ("ari_train", "ari_both")
]
assert max(_moves_before) > 0.05, _moves_before
# ria's dip: the sentence printed above names it; it is a single point (the ARI is back within
# 0.05 of its level before the dip at the next point).
_c = changes["ria"]
assert _c["largest fall of the ARI before the budget"] > 0.1, _c
_r = pilot_curves["ria"]
_dip = int(
    (
        -_r.loc[
            _r["steps"] < _c["steps of the point read at the budget (the last within 100 past it)"],
            "ari_train",
        ].diff()
    ).idxmax()
)
assert abs(_r["ari_train"][_dip + 1] - _r["ari_train"][_dip - 1]) < 0.05, _r
assert all(int(c["steps"].iloc[1]) == 600 for c in pilot_curves.values())
# "Its pooled ARI settles below its peak": at the budget, 0.05 or more below the peak before it.
_before = _r[
    _r["steps"] < _c["steps of the point read at the budget (the last within 100 past it)"]
]
assert (
    _before["ari_both"].max()
    - _r.loc[
        _r["steps"] == _c["steps of the point read at the budget (the last within 100 past it)"],
        "ari_both",
    ].item()
    > 0.05
)

# %% [markdown]
# So the pilot's curves are not flat before the dashed line: most of the change comes by the
# first point after the start (600 steps), the training-settings ARI of `ria` drops once and
# recovers at the next point, and its pooled ARI settles below its peak (the lines above give
# the numbers). What the budget rests on is the part after the dashed line: from the budget to
# twice the budget, neither ARI of either run moves by more than 0.05 and the test error by no
# more than 15%. So the study stops at `STUDY_EPOCHS` x `steps_per_epoch` gradient steps, about
# 2% of the paper's protocol, where these two runs no longer change. The pilot ran two methods
# with one seed each; whether every method of the study has levelled off by the budget is for
# chapter 8's learning curves to show. The study's data are 40 random-action episodes (8,000
# transitions on the pendulum): random actions reach every setting's dynamics with no planner
# in the loop, and what the study measures (contexts and one-step predictions) needs data that
# cover the settings, not a good controller. The study has no planner at all: no returns,
# which are chapter 6's subject (the table's planner rows for the study are the preset's
# unused defaults).

# %% [markdown]
# ## How a batch is built
#
# Eqs. 2 and 6 need *positive* pairs: two contexts from the same trajectory. A batch of $B$
# samples drawn uniformly from $|\mathcal{B}|$ transitions holds such pairs only by chance: with
# $n$ trajectories of equal length about one pair in $n$ is positive (one in 40 with 40
# trajectories, one in 400 with 400), a share that shrinks as the data grow.
# `SegmentSampler` therefore draws $B / n_{\mathrm{seg}}$ distinct trajectories and
# $n_{\mathrm{seg}}$ = `segments_per_trajectory` time steps from each, every sample with its
# own history window $\tau_{t-k:t-1}$. The paper's implementation section says the same:
# "the trajectory segments are randomly sampled from the same trajectory" (as in TMCL,
# {cite:p}`seo2020trajectory`).
#
# We train the three methods now (or reload them: `cached_run` trains each configuration once
# per version of the code and shares it with the other chapters), then draw one batch from the
# RIA run's data. The training times printed are wall-clock seconds on the machine that trained
# each run, which may have been shared with other jobs.

# %%
runs = {}
for name in METHODS:
    result, metrics = cached_run(Config.for_scale(method=name), evaluate=True, progress=False)
    runs[name] = (result, metrics)
    print(
        f"{name:16s} trained in {result.wall_time:6.1f} s on {len(result.dataset)} transitions "
        f"from {result.dataset.n_trajectories} trajectories"
    )

# %%
ria_result = runs["ria"][0]
sampler = SegmentSampler(
    ria_result.dataset,
    cfg.batch_size,
    cfg.segments_per_trajectory,
    np.random.default_rng(0),
    future_length=cfg.future_length,
)
batch = ria_result.dataset.batch(sampler.sample_index(), future_length=cfg.future_length)
print("obs", tuple(batch.obs.shape), "act", tuple(batch.act.shape))
print("history", tuple(batch.history.shape), "= [B, k, 2 D_s + D_a]")
print("future_obs", tuple(batch.future_obs.shape), "= [B, M, ds]")
print("distinct trajectories in the batch:", len(np.unique(batch.traj.numpy())))
print("distinct settings in the batch:    ", len(np.unique(batch.env_id.numpy())))
shared = batch.same_environment() & ~batch.same_trajectory()
print("pairs of different trajectories in one setting:", int(shared.sum()))

fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))
for ax, mask, title in [
    (axes[0], batch.same_trajectory(), "same trajectory: y (eqs. 2, 6)"),
    (axes[1], batch.same_environment(), "same setting: the oracle's labels"),
]:
    ax.imshow(mask.numpy(), cmap="Greys", interpolation="nearest")
    ax.set(title=title, xlabel="sample j", ylabel="sample i")
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# "Two trajectories rarely share a setting, so the two matrices are nearly the same": fewer
# than 5% of the pairs of different trajectories share a setting.
different_traj = ~batch.same_trajectory()
assert int(shared.sum()) <= 0.05 * int(different_traj.sum()), int(shared.sum())

# %% [markdown]
# Each sample carries its **{term}`future segment`**: the $M$ = `future_length` transitions
# $t, \dots, t+M-1$ right after its history window (Algorithm 1's $\tau_{t:M}$). The one
# context $\hat z = g(\tau_{t-k:t-1})$ is used for all $M$ of them, each predicted one step
# from its true state (not an open-loop rollout), and the prediction loss, the backward loss
# and the ACDE's states average over all $B \cdot M$ transitions. The authors' code does this
# with $M = 5$. A context that must serve five later steps cannot lean on what is particular
# to its own window (a momentary velocity, a torque just applied): that is the redundant
# information the paper wants $\hat z$ to drop. With $M = 1$ (`smoke`, and the book before
# this version) each context predicts only its own next transition; chapter 8 measures the
# difference.
#
# The left matrix is block-diagonal: each block is one trajectory's samples, the positives of
# eq. 2. The right one marks pairs from the same physical setting. With many train settings
# and few trajectories per batch, few pairs of trajectories share a setting (a batch often
# holds one or two such pairs; chapter 3 counts how many batches hold any), so the two
# matrices are nearly the same;
# that is why, on the pendulum, most pairs that RIA must judge by their causal effect really
# do come from different settings.
#
# `compute_losses` evaluates all the terms of this batch, the same function that `train` calls
# at every step. Below it runs with the trained RIA model (no gradient step is taken). Two of
# its names are not losses of the paper's eqs.: `reg` is PETS' regulariser of $\hat f$
# (weight decay and soft bounds on the ensemble's log-variance, which every method here keeps
# from PETS; the baselines page describes PETS), and `acde_all` is the mean ACDE over all
# pairs of the batch, logged as a diagnostic and never differentiated (section "Why the dist
# loss can rise" below uses it).

# %%
with torch.no_grad():  # only to look at the values: no gradient step here
    terms = compute_losses(ria_result.model, batch, get_method("ria"), cfg)
print({k: round(float(v), 4) for k, v in terms.items()})

# %% [markdown]
# ## Which loss trains which network
#
# Each term sends gradient only to the networks its computation passes through. The relation
# loss is computed from the head's output on two contexts; the dist loss from $\hat f$'s
# predictions under two contexts; eq. 6's weights $w$ come from the ACDE under
# `torch.no_grad` and are detached, a constant target (chapter 3). Rather than read this off the
# code, `gradient_flow` measures it: for every method it builds a small untrained model with the
# library's factory, draws one batch of pendulum data the way the trainer does, computes each
# term of `compute_losses`, back-propagates that term alone and records which networks get a
# nonzero gradient. (At a random initialisation a term whose graph reaches a network gives it a
# nonzero gradient; one whose graph does not gives exactly none. The sizes do not change where
# gradients go, so it measures at the `smoke` sizes, in about a second.)

# %%
flow = gradient_flow()
fig = plot_gradient_flow(flow, title="which loss term sends gradient to which network")
plt.show()


def reached(method, term):
    """The networks that ``term`` of ``method`` sends a nonzero gradient to."""
    rows = flow[(flow["method"] == method) & (flow["term"] == term) & flow["reaches"]]
    return set(rows["network"])


# %% tags=["remove-cell"]
# The list below, one assertion per statement.
_context = [m for m in flow["method"].unique() if m != "pets"]
for _m in flow["method"].unique():
    assert reached(_m, "nll") == ({"encoder", "dynamics"} if _m in _context else {"dynamics"}), _m
    assert reached(_m, "reg") == {"dynamics"}, _m
_used = flow[flow["used"]].groupby("method")["term"].agg(set)
for _m, _terms in _used.items():
    if "relation" in _terms:
        assert reached(_m, "relation") == {"encoder", "head"}, _m
    if "dist" in _terms:
        assert reached(_m, "dist") == {"encoder", "dynamics"}, _m
    if "backward" in _terms:
        assert reached(_m, "backward") == {"encoder", "backward_model"}, _m
assert {m for m, t in _used.items() if "relation" in t} >= {"ria", "no_intervention", "true_label"}
assert _used["ria"] == {"nll", "reg", "relation", "dist"}
for _m in ("pets", "cadm", "tmcl", "tmcl_no_adapt"):
    assert "relation" not in _used[_m] and "dist" not in _used[_m], _m
assert _used["cadm"] == {"nll", "reg", "backward"}

# %% [markdown]
# What the grid shows, for every method that has the term:
#
# - the prediction loss (eq. 1) trains $\hat f$ and the encoder $g$ (PETS has no encoder); it
#   never reaches the head;
# - PETS' regulariser trains $\hat f$ alone;
# - the relation loss (eq. 2 or eq. 6) trains the head $h$ and the encoder, and never $\hat f$:
#   in `ria` the intervention enters eq. 6 only through the weights $w$, a detached target, so
#   $\hat f$ learns nothing from the relation loss;
# - the dist loss trains the encoder and $\hat f$, not the head;
# - CaDM's backward loss trains the backward model $b$ and the encoder, not $\hat f$.
#
# So in `ria` every term but the regulariser trains the encoder; the head learns from the
# relation loss alone, and $\hat f$ from the prediction loss, the regulariser and the dist loss.
# In the methods without a relation loss (`pets`, `cadm`, `tmcl`) nothing but prediction, and
# CaDM's backward prediction, shapes the contexts. Which of these terms the contexts' clustering
# actually comes from is measured in chapter 8.

# %% [markdown]
# ## Loss curves
#
# `result.losses` holds one row per epoch: the mean of each loss term over the epoch's steps.
# The dashed lines mark the start of each iteration, where new data arrive. The dotted line of
# each method's colour in the relation panel is its **base rate**, explained below the figure.

# %%
# The base-rate loss of each run's relation loss, per iteration (ria_core.analysis.
# relation_base_rate): H(mean target) of batches drawn as the trainer drew them.
base_rates = {name: relation_base_rates(runs[name][0]) for name in METHODS}
fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained")
for name in METHODS:
    losses = pd.DataFrame(runs[name][0].losses)
    for ax, term in zip(axes, ("nll", "relation", "dist"), strict=True):
        if losses[term].abs().sum() > 0:  # a term the method does not use is logged as 0
            ax.plot(
                np.arange(len(losses)), losses[term], marker=".", color=COLOURS[name], label=name
            )
    rate = base_rates[name]["base-rate loss"].reindex(losses["iteration"]).to_numpy()
    axes[1].step(
        np.arange(len(losses)),
        rate,
        where="mid",
        ls=":",
        lw=1.6,
        color=COLOURS[name],
        label=f"{name}: base rate",
    )
starts = pd.DataFrame(ria_result.losses).query("epoch == 0").index
for ax, title in zip(
    axes, ("prediction loss (eq. 1)", "relation loss (eq. 2 / 6)", "dist loss"), strict=True
):
    for s in starts[1:]:
        ax.axvline(s - 0.5, color="grey", ls="--", lw=0.8)
    ax.set(title=title, xlabel="epoch (all iterations)")
axes[0].set_ylabel("mean over the epoch")
axes[1].set_ylabel("binary cross-entropy (nats)")
axes[2].set(yscale="log", ylabel="ACDE (std. devs of the state change)")
# One legend for the three panels: every method and its base rate appear in the relation panel.
handles, labels = axes[1].get_legend_handles_labels()
fig.legend(handles, labels, loc="outside lower center", ncols=len(METHODS))
plt.show()

# %% [markdown]
# How to read them:
#
# - The prediction loss is the Gaussian NLL of eq. 1 (up to constants, see
#   `ria_core.method.losses.gaussian_nll`), so it can fall below zero once the predicted variances
#   are small. It jumps at an iteration boundary when the new data are harder, and the
#   normalisers have been refitted.
# - The relation losses are not comparable across methods: `no_intervention` asks the head to
#   separate *every* pair of different trajectories, `ria` asks it to output the soft target
#   $w$ for them (eq. 6 is minimised at $h = y + (1 - y) w$, not at 0), and `true_label` uses
#   other labels. Each is comparable with its own **base rate**, the dotted line: the loss of a
#   head that ignores the contexts and gives every pair the same probability. The best such
#   constant is the mean target $\bar t$ of the pairs, and its loss is the binary entropy
#   $H(\bar t) = -\bar t \log \bar t - (1 - \bar t) \log(1 - \bar t)$
#   (`relation_base_rates`, from batches drawn the way the trainer drew them). For eq. 2,
#   $\bar t$ is the share of positive pairs, $(n_{\mathrm{seg}} - 1)/(B - 1)$ when a batch holds
#   $B / n_{\mathrm{seg}}$ distinct trajectories (Exercise 1 below), and the base rate (the
#   table below) lies below $\log 2 \approx 0.69$, the loss of a head that says 0.5 to every
#   pair, which is the base rate only when half the pairs are positive. For eq. 6, $\bar t$
#   also counts the soft targets $w$ of the other pairs, so `ria`'s base rate is higher, and
#   even a perfect head would keep a loss above 0 (the mean entropy of the soft targets). Its
#   $w$ comes from the run's final model (the earlier models are not kept), so `ria`'s line is
#   exact for the last iteration only.
# - The dist loss is the mean ACDE between same-trajectory contexts, for `ria` (pairs from one
#   trajectory) and `true_label` (pairs from one setting), in the unit of every ACDE here: the
#   standard deviation of the one-step state change, per state dimension (chapter 3). Its raw
#   value is not a good gauge of progress, and it can *rise* while the contexts get better: the
#   cells after the next show why.
#
# ### The relation loss against its base rate
#
# The table gives each run's mean target and base rate per iteration, and the lines printed
# above it compare each relation loss with its base rate.

# %%
slots = cfg.batch_size // cfg.segments_per_trajectory  # distinct trajectories a batch asks for
base_table = pd.concat(base_rates, names=["method"]).round(3)
rate_lines = []
for name in METHODS:
    losses = pd.DataFrame(runs[name][0].losses)
    rate = base_rates[name]["base-rate loss"].reindex(losses["iteration"]).to_numpy()
    gap = losses["relation"].to_numpy() - rate
    last = losses["iteration"] == cfg.iterations - 1
    rate_lines.append(
        f"- `{name}`: last iteration, relation loss {losses.loc[last, 'relation'].mean():.3f} "
        f"against a base rate of {base_rates[name]['base-rate loss'].iloc[-1]:.3f} (least "
        f"possible loss {base_rates[name]['least loss'].iloc[-1]:.3f}); over all epochs the loss "
        f"is between {gap.min():+.3f} and {gap.max():+.3f} from its base rate."
    )
first_rates = base_rates["no_intervention"].iloc[0]
if first_rates["trajectories"] < slots:
    second_rates = base_rates["no_intervention"].iloc[1]
    n0, p0, h0 = first_rates[["trajectories", "mean target", "base-rate loss"]]
    p1, h1 = second_rates[["mean target", "base-rate loss"]]
    rate_lines.append(
        f"\nIteration 0's data hold {int(n0)} trajectories, fewer than the {slots} a batch "
        "draws, so the sampler draws them with replacement and one trajectory can fill several "
        f"slots of a batch: {p0:.1%} of the pairs are positives of eq. 2 and the base rate is "
        f"{h0:.3f}. From iteration 1 on there are enough trajectories for {slots} distinct ones "
        f"per batch: {p1:.1%} positives, base rate {h1:.3f}. That is the drop of the eq. 2 "
        f"losses at the first dashed line (epoch {cfg.epochs_per_iteration}): the labels "
        "change, not the head."
    )
else:
    rate_lines.append(
        f"\nEvery iteration's data hold at least the {slots} trajectories a batch draws, so the "
        "share of positives, and the base rate of eq. 2, is the same in every iteration."
    )
display(Markdown("\n".join(rate_lines)))
base_table

# %% tags=["remove-cell"]
# The bullets above: eq. 2's base rate is H of the share of positives, below log 2; eq. 6's
# is higher and its least loss above 0.
_share = (cfg.segments_per_trajectory - 1) / (cfg.batch_size - 1)
for _name in ("no_intervention", "true_label"):
    _b = base_rates[_name]
    assert (_b["least loss"] == 0).all(), _b
    assert (_b["base-rate loss"] < np.log(2)).all(), _b
_last = base_rates["no_intervention"].iloc[-1]
assert _last["trajectories"] >= slots and abs(_last["mean target"] - _share) < 1e-6, _last
_ria = base_rates["ria"].iloc[-1]
assert _ria["base-rate loss"] > base_rates["no_intervention"]["base-rate loss"].iloc[-1], _ria
assert _ria["least loss"] > 0, _ria
# The paper's concat head does no better than its base rate under eq. 2 (chapter 4 says why):
# no epoch's loss is more than 0.03 below the line where a batch holds distinct trajectories
# (the line is exact there), nor more than 0.05 where it draws them with replacement (each
# epoch's batches then hold more or fewer repeats than the line's average).
for _name in ("no_intervention", "true_label"):
    _losses = pd.DataFrame(runs[_name][0].losses)
    _b = base_rates[_name]
    _rate = _b["base-rate loss"].reindex(_losses["iteration"]).to_numpy()
    _gap = _losses["relation"].to_numpy() - _rate
    _distinct = (_b["trajectories"] >= slots).reindex(_losses["iteration"]).to_numpy()
    assert np.all(_gap[_distinct] > -0.03), (_name, _gap)
    assert _gap.min() > -0.05, (_name, _gap)
    # "Read against log 2, the same curves would suggest a head that had learned something."
    assert _losses["relation"].iloc[-1] < np.log(2), _losses["relation"]
# The drop at the first boundary is the base rate's: where iteration 0 draws with replacement,
# the base rate falls by more than 0.1 and each eq. 2 loss (second half of each iteration)
# falls with it, to within half of that step.
for _name in ("no_intervention", "true_label") if first_rates["trajectories"] < slots else ():
    _b = base_rates[_name]
    _drop = _b.iloc[0]["base-rate loss"] - _b.iloc[1]["base-rate loss"]
    assert _drop > 0.1, (_name, _b)
    _l = pd.DataFrame(runs[_name][0].losses)
    _half = _l["epoch"] >= cfg.epochs_per_iteration // 2
    _fall = (
        _l.loc[_half & (_l["iteration"] == 0), "relation"].mean()
        - _l.loc[_half & (_l["iteration"] == 1), "relation"].mean()
    )
    assert abs(_fall - _drop) < 0.5 * _drop, (_name, _fall, _drop)

# %% [markdown]
# So the paper's head under eq. 2 (`no_intervention`, and `true_label` with its other labels)
# never gets meaningfully below its base rate: it scores pairs no better than the constant
# share of positives, which is chapter 4's finding for an additive head on contexts with as
# many partners of each kind as each other. Read against $\log 2$, the same curves would
# suggest a head that had learned something. `ria`'s line says how far its head gets beyond a
# constant under eq. 6 in the last iteration (the line printed above); a loss above the base
# rate means the head does worse than that constant.
#
# ### Why the dist loss can rise
#
# An ACDE is a difference between two predictions of $\hat f$ that differ only in $\hat z$.
# At initialisation $\hat f$ barely depends on $\hat z$, so *every* ACDE is close to 0, the
# dist loss included. As $\hat f$ learns to use the context (the prediction loss asks for
# it), all ACDEs grow, those between contexts of one trajectory too. The fair gauge is the
# dist loss *relative to* the ACDE between all pairs of the batch, which `train` logs beside
# it as `acde_all` (a diagnostic, not a loss term): the dist loss asks for same-trajectory
# pairs to be close compared with the rest.

# %%
log = pd.DataFrame(ria_result.losses)
# Every line here is ria's, so all take ria's colour; line styles tell the quantities apart
# (other colours would read as other methods, as in the figure above).
ria_colour = COLOURS["ria"]
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
axes[0].plot(
    log.index, log["dist"], "-", marker=".", color=ria_colour, label="dist loss (same trajectory)"
)
axes[0].plot(
    log.index,
    log["acde_all"],
    "--",
    marker="s",
    ms=3,
    color=ria_colour,
    label="mean ACDE, all pairs",
)
axes[0].set(
    title="ria: raw ACDEs",
    xlabel="epoch (all iterations)",
    ylabel="ACDE (std. devs of the state change)",
    yscale="log",
)
ratio_log = log["dist"] / log["acde_all"]
axes[1].plot(
    log.index,
    ratio_log,
    ":",
    marker="^",
    ms=4,
    color=ria_colour,
    label="dist loss / mean ACDE, all pairs",
)
axes[1].set(title="dist loss / mean ACDE of all pairs", xlabel="epoch (all iterations)")
fig.legend(loc="outside lower center", ncols=3)
plt.show()
first_epoch, last_epoch = log.iloc[0], log.iloc[-1]
display_text = (
    f"From the first epoch to the last, the dist loss went from {first_epoch['dist']:.4g} to "
    f"{last_epoch['dist']:.4g} ({'up' if last_epoch['dist'] > first_epoch['dist'] else 'down'}"
    f"), the mean ACDE of all pairs from {first_epoch['acde_all']:.4g} to "
    f"{last_epoch['acde_all']:.4g}, and their ratio from {ratio_log.iloc[0]:.3f} to "
    f"{ratio_log.iloc[-1]:.3f} ({'down' if ratio_log.iloc[-1] < ratio_log.iloc[0] else 'up'})."
)
print(display_text)

# %% tags=["remove-cell"]
if SCALE != "smoke":  # a smoke run takes a few dozen steps: too short to learn anything
    assert ratio_log.iloc[-1] < ratio_log.iloc[0], ratio_log.tolist()

# %% [markdown]
# The printed line gives this build's numbers. In a run long enough to learn (book scale and
# above), the ratio falls while the raw dist loss need not: contexts of one trajectory end up
# far closer, *relative to the spread of all contexts*, than they started, even when the raw
# number grows with the model's use of $\hat z$. The stored study runs (chapter 8's re-run,
# `results/study`) show it over 3,000 steps (the line above the table names the
# seeds that log `acde_all`; every run of the re-run does):

# %%
study_losses = load_losses(Path("..") / "results" / "study")
pendulum_ria = (study_losses["env"] == "pendulum") & (study_losses["method"] == "ria")
logged = study_losses[pendulum_ria & study_losses["acde_all"].notna()]
ends = []
for seed, run_log in logged.groupby("seed"):
    first, last = run_log.iloc[0], run_log.iloc[-1]
    ends.append(
        {
            "seed": seed,
            "dist, first epoch": first["dist"],
            "dist, last epoch": last["dist"],
            "ratio, first epoch": first["dist"] / first["acde_all"],
            "ratio, last epoch": last["dist"] / last["acde_all"],
        }
    )
study_ends = pd.DataFrame(ends).set_index("seed")
all_seeds = sorted(study_losses.loc[pendulum_ria, "seed"].unique())
without = [s for s in all_seeds if s not in study_ends.index]
print(
    f"stored ria study runs: seeds {', '.join(map(str, all_seeds))}; with acde_all logged: "
    f"{', '.join(map(str, study_ends.index))}"
    + (f"; without it: {', '.join(map(str, without))}" if without else "")
)
study_ends.round(4)

# %% tags=["remove-cell"]
assert len(study_ends) == len(all_seeds) == 10, study_ends  # "every run of the re-run does"
assert (study_ends["dist, last epoch"] > study_ends["dist, first epoch"]).all(), study_ends
assert (study_ends["ratio, last epoch"] < study_ends["ratio, first epoch"]).all(), study_ends

# %% [markdown]
# In every stored study run of `ria` in the table, the dist loss at the last epoch is *higher* than
# at the first, and its ratio to the mean ACDE of all pairs is *lower*: the rise is the model
# learning to use $\hat z$, not the contexts of a trajectory drifting apart.

# %%
final = {name: runs[name][0].losses[-1] for name in METHODS}
for name, row in final.items():
    print(
        f"{name:16s} last epoch: nll {row['nll']:8.4f}  relation {row['relation']:.4f}"
        f"  dist {row['dist']:.4f}  ({int(row['steps'])} steps)"
    )

# %% [markdown]
# ## One-step prediction error
#
# `cached_run(..., evaluate=True)` also evaluates each run (`ria_core.experiment.evaluation`). The
# one-step prediction error is the mean over held-out transitions and state dimensions of
# $(\mu(s, a, \hat z) - s')^2$ in raw observation space, where $\mu$ is the ensemble-mean
# prediction and $\hat z$ is encoded from the transition's real history. The held-out data are
# random-action episodes, fresh ones in the train settings and in the *test* settings, which no
# model has seen.
#
# Which test settings the held-out episodes cover sets the size of this number more than the
# model does: a squared error is dominated by the settings furthest out, the heavy, short
# pendulums of the last group (mass 1.6 to 1.8, length 0.2 to 0.4, chapter 1). This build's
# test error averages `cfg.eval_transitions` transitions in the test settings printed next,
# chosen by `pick_settings` from this scale's `eval_settings`. Chapter 8's earlier study took
# its test error from one episode in each of the first ten test settings in list order, which
# leave that group out, and its re-run from every test setting in the model's normalised
# space; so the three test errors of the book are not on one scale, and a smaller number
# there does not mean a better model than this one.

# %%
_test = spec.settings("test")
eval_test_ids = pick_settings(cfg, "test")
print(
    "test settings of this table: "
    + ", ".join(
        f"{i} (mass {_test[i]['mass']:g}, length {_test[i]['length']:g})" for i in eval_test_ids
    )
)
heavy_group = [i for i, s in enumerate(_test) if s["mass"] >= 1.6]
print(
    f"the heaviest group (settings {heavy_group[0]}-{heavy_group[-1]}) is in:",
    bool(set(heavy_group) & set(eval_test_ids)),
)

# %% tags=["remove-cell"]
# "the heavy, short pendulums of the last group (mass 1.6 to 1.8, length 0.2 to 0.4)"
assert {(_test[i]["mass"], _test[i]["length"]) for i in heavy_group} == {
    (1.6, 0.2),
    (1.6, 0.4),
    (1.8, 0.2),
    (1.8, 0.4),
}
assert heavy_group == list(range(len(_test) - 4, len(_test)))  # the last group
# "the first ten test settings in list order leave that group out"
assert not set(heavy_group) & set(range(10))

# %%
rows = []
for name in METHODS:
    metrics = runs[name][1]
    open_loop = metrics["open_loop_error"]
    rows.append(
        {
            "method": name,
            "pred. error train": metrics["prediction_error"]["train"],
            "pred. error test": metrics["prediction_error"]["test"],
            "test / train": metrics["prediction_error"]["test"]
            / metrics["prediction_error"]["train"],
            f"open loop h={cfg.open_loop_horizon} train": open_loop["train"][-1],
            f"open loop h={cfg.open_loop_horizon} test": open_loop["test"][-1],
        }
    )
table = pd.DataFrame(rows).set_index("method")
table.style.format("{:.4g}")

# %%
# Colour = method (as in every figure); the hatch marks the unseen test settings.
fig, ax = plt.subplots(figsize=(6.5, 3.6))
x = np.arange(len(METHODS))
bar_colours = [COLOURS[name] for name in METHODS]
ax.bar(x - 0.2, table.loc[list(METHODS), "pred. error train"], 0.4, color=bar_colours)
ax.bar(
    x + 0.2,
    table.loc[list(METHODS), "pred. error test"],
    0.4,
    color=bar_colours,
    hatch="//",
    edgecolor="white",
)
ax.set_xticks(x, METHODS)
ax.set(yscale="log", ylabel="one-step MSE (log scale)", title="one-step prediction error")
split_keys = [
    plt.Rectangle((0, 0), 1, 1, color="0.5", label="train settings"),
    plt.Rectangle(
        (0, 0), 1, 1, color="0.5", hatch="//", ec="white", label="test settings (unseen)"
    ),
]
ax.legend(handles=split_keys)
fig.tight_layout()
plt.show()

# %%
best_test = table["pred. error test"].idxmin()
ratio = table.loc["no_intervention", "pred. error test"] / table.loc["ria", "pred. error test"]
print(
    f"test error / train error: {table['test / train'].min():.0f}x to "
    f"{table['test / train'].max():.0f}x"
)
print(f"lowest test error: {best_test}")
print(f"no_intervention / ria test error: {ratio:.2f}")
print(f"paper, pendulum test prediction error: {PREDICTION_ERROR['pendulum']}")
worse_on_test = [name for name in METHODS if table.loc[name, "test / train"] > 1]
if len(worse_on_test) == len(METHODS):
    print("every model predicts the unseen test settings worse than the train settings")
else:
    print(
        f"only {', '.join(worse_on_test) or 'none'} of {', '.join(METHODS)} predict the test "
        "settings worse than the train settings: the others have learned the train settings "
        "too little for the difference to show"
    )

# %% tags=["remove-cell"]
# The paper's pendulum prediction error is lowest for RIA (the paragraph below).
assert min(PREDICTION_ERROR["pendulum"], key=PREDICTION_ERROR["pendulum"].get) == "RIA"

# %% [markdown]
# The "test / train" column (its range printed above) compares each model's error on the unseen
# settings with its error on the train settings, and the last printed line says which models
# do worse on the unseen ones. Every test pendulum's mass and length lie outside the train
# ranges; the heavy, short ones swing faster than anything in the data, and group 3 responds to
# torque more strongly than any train setting (chapter 1). So predicting them is
# extrapolation, and a mean squared error is
# dominated by the few settings furthest out; a model that has learned the train settings well
# is the one that shows the gap. The printed lines also say which method is
# best here and by how much; one seed of a short run cannot tell such differences from chance,
# so read them as a first look, not as a result. The paper reports test prediction errors for
# the pendulum (printed above, with RIA lowest), but it does not fully define its metric (the
# space, normalisation and data behind it), so its figures and ours are not on one scale.
# The paper also observes, in its ablation, that on the pendulum the model *without* the
# intervention reaches a lower prediction error on the training settings yet lower returns,
# which it reads as over-fitting to the training environments; a low train error alone is not
# the goal.
#
# ## Open-loop error curves
#
# A planner does not use the model for one step: it chains $H$ predictions. The open-loop
# curve starts from a real state, holds $\hat z$ at its value from the real history before the
# start, feeds the model its own predictions and the real actions, and records the mean squared
# error $j$ steps ahead.

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
steps_ahead = np.arange(1, cfg.open_loop_horizon + 1)
for ax, split in zip(axes, ("train", "test"), strict=True):
    for name in METHODS:
        curve = runs[name][1]["open_loop_error"][split]
        ax.plot(steps_ahead, curve, marker=".", color=COLOURS[name], label=name)
    ax.set(title=f"{split} settings", xlabel="steps ahead j", yscale="log")
axes[0].set_ylabel("MSE (log scale)")
axes[0].legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# Errors compound: a small one-step error grows many-fold over the horizon (the factors are
# printed below), and on the unseen settings the curve starts far higher. The first
# `cfg.planner.horizon` steps are the part of the curve that matters for control (next
# chapter): that is how far the planner trusts the model.

# %%
h = min(cfg.planner.horizon, cfg.open_loop_horizon)
for name in METHODS:
    curve = runs[name][1]["open_loop_error"]
    print(
        f"{name:16s} error {h} steps ahead: train {curve['train'][h - 1]:.4g}"
        f"  test {curve['test'][h - 1]:.4g}"
        f"  (x{curve['test'][h - 1] / curve['test'][0]:.0f} the error after one open-loop step)"
    )

# %% tags=["remove-cell"]
# Errors compound (the error h steps ahead exceeds the one-step error on both splits), and the
# curve on the unseen settings starts higher than on the train settings.
for name in METHODS:
    curve = runs[name][1]["open_loop_error"]
    for split in ("train", "test"):
        assert curve[split][h - 1] > curve[split][0], (name, split, curve[split])
    assert curve["test"][0] > curve["train"][0], (name, curve)

# %% [markdown]
# ### Why the curve's first point is not the one-step error of the table
#
# The first point of an open-loop curve ($j = 1$) is a one-step prediction from a real state,
# with $\hat z$ from the real history before it: what the one-step table measures. Yet the two
# numbers need not agree (compare the table's columns with the curves' first points). They
# average the same squared error over different transitions of the held-out episodes: the
# table (`prediction_error`) over every held-out transition, `cfg.eval_transitions` per split;
# the curve (`open_loop_errors`) over a few random start steps of each held-out episode, and only
# steps with a full history window ($t \ge k$) and $h$ steps left. Below, on fresh held-out
# test episodes drawn the way the evaluation draws them (`heldout_data`), the `ria` model's
# one-step error three ways: over every transition, over every step the curve could start
# from, and over the curve's own start steps.

# %%
ria_model = runs["ria"][0].model
fresh_test = heldout_data(cfg, "test", seed=cfg.seed + 50_000)
one_step = {
    "every transition (as the table averages)": prediction_error(ria_model, fresh_test),
    "every step with a full window, t >= k": open_loop_errors(
        ria_model, fresh_test, 1, starts_per_traj=spec.episode_length
    )[0],
    "the curve's start steps (its first point)": open_loop_errors(
        ria_model, fresh_test, cfg.open_loop_horizon
    )[0],
}
starts_default = inspect.signature(open_loop_errors).parameters["starts_per_traj"].default
print(
    f"{len(fresh_test)} transitions in {fresh_test.n_trajectories} episodes; the curve starts "
    f"from {starts_default} steps of each, {starts_default * fresh_test.n_trajectories} in all"
)
for how, value in one_step.items():
    print(f"one-step test error over {how:44s} {value:.4g}")
all_rows, full_window, curve_starts = one_step.values()
print(
    f"full windows vs every transition: {full_window / all_rows - 1:+.0%}; "
    f"the curve's starts vs every transition: {curve_starts / all_rows - 1:+.0%}"
)

# %% tags=["remove-cell"]
# The paragraph below: the curve samples a few starts per episode, and over every step it could
# start from the one-step error is close to the table's average (within 30%).
assert starts_default < spec.episode_length - cfg.model.history_len
assert abs(full_window / all_rows - 1) < 0.3, one_step

# %% [markdown]
# Over every step with a full history window the one-step error is close to the average over
# all transitions (the first and second lines): leaving out each episode's first $k$ steps,
# whose windows are partly empty, changes little. The curve's own first point averages only the
# few start steps printed above, a small sample, so it can land away from the average of all of
# them (by the share printed last). The table is the estimate of the one-step error; the curves
# are for how fast the error grows with $j$.

# %% [markdown]
# ## Running the paper's protocol
#
# The command-line tool `ria` runs the same code at any scale and writes a run folder
# (`config.json`, `losses.csv`, `model.pt`, `data.npz`, `metrics.json`):
#
# ```bash
# ria train --env pendulum --method ria --scale paper --out runs/pendulum-ria-0
# ria run   --env pendulum --method ria --scale paper --out runs/pendulum-ria-0   # + evaluate
# ria sweep --envs pendulum --methods ria,no_intervention,true_label --seeds 0,1,2 \
#           --scale paper --out runs/ --jobs 3
# ```
#
# `ria train` runs Algorithm 1 only; `ria run` trains with MPC collection and then evaluates
# (returns, prediction errors, open-loop curves); `ria sweep` runs a grid of families, methods
# and seeds and skips the runs already complete. At paper scale a pendulum run takes hours on a
# CPU (most of it in MPC collection and evaluation); `--device auto` uses a GPU when there is
# one. The paper averages its returns over ten runs for RIA and three for the baselines.
#
# ## Exercises
#
# ### Exercise 1: positives in a batch
#
# In a batch of $B$ = `cfg.batch_size` samples, $n_{\mathrm{seg}}$ =
# `cfg.segments_per_trajectory` from each trajectory, what fraction of the ordered pairs
# $(i, j)$, $i \ne j$, are positives of eq. 2 (same trajectory)? Give a formula in $B$ and
# $n_{\mathrm{seg}}$, evaluate it for this build's config and
# store it in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # Each sample has n_seg - 1 partners in its trajectory among B - 1 others.
    B, n_seg = cfg.batch_size, cfg.segments_per_trajectory
    answer_1 = (n_seg - 1) / (B - 1)

# %%
same = batch.same_trajectory().numpy()
off_diagonal = ~np.eye(len(same), dtype=bool)
measured_1 = same[off_diagonal].mean()
if check("answer_1", answer_1, measured_1, hint="count only the pairs i != j"):
    print(f"{answer_1:.4f} of the pairs are positives")

# %% [markdown]
# ### Exercise 2: how many gradient steps?
#
# From the configuration alone (`cfg.iterations`, `cfg.episodes_per_iteration`,
# `spec.episode_length`, `cfg.batch_size`, `cfg.epochs_per_iteration`,
# `cfg.max_steps_per_epoch`), compute how many gradient steps the RIA run took *in its last
# iteration*, without `Config.gradient_steps`. Store it in `answer_2`; the check compares it
# with the steps logged in `result.losses`.

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # The last iteration trains on all data collected so far.
    n_data = cfg.iterations * cfg.episodes_per_iteration * spec.episode_length
    per_epoch = max(1, n_data // cfg.batch_size)
    if cfg.max_steps_per_epoch is not None:
        per_epoch = min(per_epoch, cfg.max_steps_per_epoch)
    answer_2 = per_epoch * cfg.epochs_per_iteration

# %%
logged = pd.DataFrame(ria_result.losses)
logged_2 = int(logged.loc[logged["iteration"] == cfg.iterations - 1, "steps"].sum())
hint_2 = "the last iteration trains on all the data so far; did you cap the steps per epoch?"
if check("answer_2", answer_2, logged_2, hint=hint_2):
    print(f"{answer_2} gradient steps in the last iteration")

# %% [markdown]
# ### Exercise 3: a config for a longer run
#
# Build, with `Config.for_scale(...)` and overrides only, a configuration that keeps this
# build's preset but trains with the paper's number of epochs per iteration and no cap on the
# steps per epoch. Store it in `answer_3` (do not train it: `cached_run(answer_3)` would).

# %%
answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    answer_3 = Config.for_scale(
        epochs_per_iteration=paper_cfg.epochs_per_iteration, max_steps_per_epoch=None
    )

# %%
# This build's preset with the two changes the exercise asks for, and nothing else.
expected_3 = dataclasses.replace(
    cfg, epochs_per_iteration=paper_cfg.epochs_per_iteration, max_steps_per_epoch=None
)
hint_3 = "Config.for_scale(...) with two overrides: the epochs of paper_cfg, no step cap"
if check("answer_3", answer_3, expected_3, hint=hint_3):
    print(f"{answer_3.gradient_steps(spec.episode_length)} gradient steps instead of {ours_steps}")

# %% [markdown]
# ## Summary
#
# - Algorithm 1 alternates collecting episodes in freshly drawn train settings with training
#   the encoder, the dynamics model and the relational head on all data so far; `train(config)`
#   implements it for every method, which differ only in their loss terms.
# - A batch holds `segments_per_trajectory` samples from each of several trajectories, so every
#   sample has positives for the relation loss, and the ACDE compares every pair of contexts.
# - Each loss term trains only the networks its computation passes through
#   (`gradient_flow`): the relation loss the head and the encoder, never $\hat f$ (eq. 6's
#   weights are a detached target); the dist loss the encoder and $\hat f$; the prediction loss
#   $\hat f$ and the encoder.
# - `result.losses` logs the prediction, relation and dist losses per epoch;
#   `cached_run(..., evaluate=True)` adds one-step prediction errors and open-loop error curves
#   on held-out train and test settings. A relation loss is read against its base rate
#   (`relation_base_rates`), not against $\log 2$; the base rate changes when the sampler must
#   repeat trajectories in a batch.
# - A model that has learned the train settings predicts the unseen test settings far worse
#   (the printout of the one-step errors says which models do here), and errors compound over
#   an open-loop horizon. The book-scale runs are far smaller than the paper's protocol (see the
#   budget above), so their comparisons between methods are indicative only; `ria run` and
#   `ria sweep` run the paper's scale.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sec. 3 (losses), Sec. 4 (experiments) and the appendix
#   (Algorithm 1, training details).
# - {cite:t}`chua2018deep` (PETS): the probabilistic ensemble and its NLL.
# - {cite:t}`lee2020context` (CaDM): the protocol RIA follows.
# - {cite:t}`seo2020trajectory` (TMCL): segments sampled from one trajectory.
