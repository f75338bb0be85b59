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
# This chapter trains the method. It prints the paper's training procedure (Algorithm 1 of
# its appendix) next to the library's `train`, shows how a mini-batch gives every sample
# *positives* (other samples of its trajectory), measures which loss term trains which
# network, and compares RIA, its ablation without the intervention and the true-label oracle
# after training: loss curves, one-step prediction errors and open-loop error curves, on the
# training settings and on unseen test settings.

# %% tags=["hide-input"]
# %matplotlib inline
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
    chapter_card,
    check,
    check_form,
    collected_transitions,
    compute_losses,
    config_field,
    current_scale,
    get_family,
    get_method,
    gradient_flow,
    heldout_data,
    load_losses,
    method_colors,
    networks_reached,
    pick_settings,
    plot_gradient_flow,
    relation_base_rates,
    solutions_enabled,
)

SCALE = current_scale()
METHODS = ("ria", "no_intervention", "true_label")
COLOURS = method_colors(METHODS)  # the book's one colour per method, in every figure
cfg = Config.for_scale()  # this build's preset: RIA on the pendulum, seed 0
paper_cfg = Config.for_scale("paper")  # the paper's protocol, for comparison only
study_cfg = Config.for_scale("study")  # the stored study of the research record
spec = get_family(cfg.env)
print("scale:", SCALE, "| env:", cfg.env, "| method:", cfg.method, "| seed:", cfg.seed)

# %% tags=["remove-input"]
chapter_card("05_training")

# %% [markdown]
# **Core:** Algorithm 1, how a batch is built, which loss trains which network, the loss
# curves and the one-step errors (about 25 minutes). The configuration table, the base-rate
# table and the open-loop curves can wait for a second reading. How the study's budget was
# chosen, and other engineering measurements, are in the research record,
# {doc}`r8_method_engineering`.
#
# **You need** the losses of the previous chapters: the prediction loss (eq. 1), the relation
# loss (eq. 2), the ACDE distance (eq. 5) and the intervention relation loss (eq. 6), and the
# pendulum family of chapter 1.

# %% [markdown]
# ## Algorithm 1
#
# The paper {cite:p}`guo2022relational` trains three learnable functions: the relational
# encoder $g(\cdot; \phi)$, the dynamics model $\hat f(\cdot; \theta)$ and the
# {term}`relational head` $h(\cdot; \varphi)$. It alternates data collection and model
# fitting. Its appendix writes (notation tidied):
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
# > $\qquad$ sample $B$ samples from $\mathcal{B}$, each a history window $\tau_{t-k:t-1}$
# > and its future segment $\tau_{t:M}$ \
# > $\qquad$ contexts $\hat z = g(\tau_{t-k:t-1}; \phi)$ for every sample \
# > $\qquad$ similarities $w$ of every pair of contexts (the intervention, eq. 5) \
# > $\qquad$ $\mathcal{L}^{tot} = \mathcal{L}^{pred}_{\phi,\theta}(\tau_{t:M}, \hat z) +
# > \mathcal{L}^{i\text{-}relation}_{\phi,\varphi}(\hat z) +
# > \mathcal{L}^{dist}_{\phi,\theta}(\tau_{t:M}, \hat z)$ \
# > $\qquad$ $\theta, \phi, \varphi \gets \theta, \phi, \varphi - \nabla \frac{1}{B}
# > \mathcal{L}^{tot}$ (Adam)
#
# Two of its names need a definition. **TaskHorizon** is the length of one collected episode:
# the loop runs one real step per $t$, 200 steps on the pendulum (`spec.episode_length`).
# **$\tau_{t:M}$**, the {term}`future segment`, is the $M$ transitions
# $(s_{t+m}, a_{t+m}, s_{t+m+1})$, $m = 0, \dots, M-1$, right after the history window
# $\tau_{t-k:t-1}$ ($k$ transitions). The one context of the window must predict all $M$ of
# them; the paper writes the window and the segment with the same $t$.
#
# The three loss terms come from the previous chapters. The prediction loss is the Gaussian
# negative log-likelihood of the next state {cite:p}`chua2018deep`, averaged over the $B$
# samples of a mini-batch (the paper writes $N$ for the batch size; this book writes $B$):
#
# $$
# \mathcal{L}^{pred}_{\theta,\phi} = -\frac{1}{B} \sum_{i=1}^{B}
#   \log \hat f\big(s^i_{t+1} \mid s^i_t, a^i_t, g(\tau^i_{t-k:t-1}; \phi); \theta\big).
# \tag{1}
# $$
#
# The intervention relation loss is a binary cross-entropy. For a pair from different
# trajectories, its target is the causal-effect similarity $w^{i,j} = \exp(-d^{i,j} / \beta)$:
#
# \begin{align*}
# \mathcal{L}^{i\text{-}relation}_{\varphi,\phi}
#   &= -\frac{1}{B(B-1)} \sum_{i,j}
#   \Big[\big(y^{i,j} + (1 - y^{i,j}) w^{i,j}\big) \log h([\hat z^i, \hat z^j]) \\
#   &\qquad + (1 - y^{i,j})(1 - w^{i,j}) \log\big(1 - h([\hat z^i, \hat z^j])\big)\Big], \tag{6}
# \end{align*}
#
# with $d^{i,j} = \mathrm{ACDE}_{\hat z^i, \hat z^j}$ of eq. 5. The dist loss is the mean
# $\mathrm{ACDE}$ between contexts of the *same* trajectory: it pulls them to the same causal
# effect.
#
# :::{admonition} Algorithm 1 in the code, line by line
# :class: dropdown
# `train(config)` is this loop. Each line has its counterpart:
#
# - *sample environments, collect with the model*: `collect(cfg.env, "train",
#   cfg.episodes_per_iteration, policy, ...)`, one freshly drawn training setting per
#   episode; random actions in iteration 0, then the MPC agent, unless
#   `cfg.collect == "random"`;
# - *$\mathcal{B} \gets \mathcal{B} \cup \dots$*: `dataset.add(new)`; then the input, target
#   and history normalisers are refitted on all data so far;
# - *each dynamics training iteration*: `cfg.epochs_per_iteration` epochs over all data so
#   far, each at most `cfg.max_steps_per_epoch` gradient steps;
# - *sample a batch*: `SegmentSampler` (next sections);
# - *contexts, $w$, $\mathcal{L}^{tot}$*: `compute_losses(model, batch, method, cfg)`;
# - *update*: one Adam step on `terms["total"]`, learning rate `cfg.lr`.
# :::
#
# The same trainer runs every method: a method only switches loss terms on and off.
# `no_intervention` replaces eq. 6 by eq. 2 (positives = same trajectory, all other pairs
# negative) and has no dist loss. `true_label` uses eq. 2 and the dist loss with the *true*
# environment ids as labels: an oracle that the unsupervised methods cannot have.

# %% tags=["remove-cell"]
# "TaskHorizon ... 200 steps on the pendulum"
assert spec.episode_length == 200

# %% [markdown]
# ## The configuration: this book versus the paper
#
# `Config.for_scale()` returns the preset of the scale named by `RIA_SCALE`. Its fields decide
# how much data a run sees and how long it trains. The table below sets this build
# beside the study of the research record and the `paper` preset, built from the paper's appendix and
# the authors' released code. An epoch is one pass over the data so far ($|\mathcal{B}| / B$
# steps), so with no cap the steps per epoch grow with every iteration;
# `Config.gradient_steps(episode_length)` adds them up (printed under the table).

# %% tags=["hide-input"]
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
config_table = pd.DataFrame(
    {
        "meaning": [meaning for _, meaning in FIELDS],
        f"this build ({SCALE})": [str(config_field(cfg, f)) for f, _ in FIELDS],
        "study": [str(config_field(study_cfg, f)) for f, _ in FIELDS],
        "paper": [str(config_field(paper_cfg, f)) for f, _ in FIELDS],
    },
    index=[f for f, _ in FIELDS],
)
display(config_table)
ours_data = collected_transitions(cfg, spec.episode_length)
paper_data = collected_transitions(paper_cfg, spec.episode_length)
ours_steps = cfg.gradient_steps(spec.episode_length)
paper_steps = paper_cfg.gradient_steps(spec.episode_length)
print(f"this build: {ours_data:7d} transitions, {ours_steps:6d} gradient steps")
print(f"paper:      {paper_data:7d} transitions, {paper_steps:6d} gradient steps")
print(f"ratio:      {paper_data / ours_data:7.1f} x data, {paper_steps / ours_steps:6.1f} x steps")

# %% [markdown]
# :::{important}
# The book's runs are small on purpose: the whole book must build in minutes on a laptop.
# They show that the pipeline works and how the quantities behave, not the paper's numbers.
# Two differences matter beyond size. At book scale the collection stays random (`collect`
# in the table) instead of MPC, so the data never contain the swing-up-and-balance states
# that a good controller visits. And the ACDE is an unbiased estimate from a subset of states
# and one ensemble member per step (`acde_states`, `acde_members`): cheaper, but noisier.
# :::
#
# **How long the study trains.** The research record's study trains for `STUDY_EPOCHS` ×
# `steps_per_epoch` = 3,000 gradient steps, about 2% of the paper's, on 40 random-action
# episodes (8,000 transitions). The budget was read off two pilot learning curves (`ria` and
# `ria_symmetric`, one seed each, run to twice the budget). What stops changing there is
# precise: from the budget to twice the budget, neither run's k-means ARI (chapter 7) moves by
# more than 0.05, and the test prediction error by no more than 15%. What does not stop is
# learning before the budget: the research record's study curves show `ria`'s mean ARI on the training
# settings still rising, by more than 0.05 over the last 1,200 steps before it. So the budget
# is where the pilot's curves level off, not where every quantity has stopped moving. The
# research record ({doc}`r8_method_engineering`) shows the pilot's curves.

# %% tags=["remove-cell"]
# The paragraph above, from the pilot's stored curves (the research record reads them in full).
_pilot = json.loads((Path("..") / "bench" / "results" / "study_budget.json").read_text())
_budget_steps = STUDY_EPOCHS * study_cfg.steps_per_epoch
assert _budget_steps == 3000 == study_cfg.gradient_steps(spec.episode_length)
assert 0.015 < _budget_steps / paper_steps < 0.025  # "about 2% of the paper's"
assert collected_transitions(study_cfg, spec.episode_length) == 8000
assert study_cfg.episodes_per_iteration == 40 and study_cfg.collect == "random"
assert {run["method"] for run in _pilot["runs"]} == {"ria", "ria_symmetric"}
for _run in _pilot["runs"]:
    _curve = pd.DataFrame(_run["curve"])
    _at = _curve[_curve["steps"] <= _budget_steps + 100].iloc[-1]
    _later = _curve[_curve["steps"] > _at["steps"]]
    assert _curve["steps"].iloc[-1] >= 2 * _budget_steps
    for _col in ("ari_train", "ari_both"):
        assert (_later[_col] - _at[_col]).abs().max() < 0.05, (_run["method"], _col)
    _err = (_later["pred_error_test"] - _at["pred_error_test"]) / _at["pred_error_test"]
    assert _err.abs().max() < 0.15, _run["method"]

# %% [markdown]
# ## How a batch is built
#
# Eqs. 2 and 6 need *positive* pairs: two contexts from the same trajectory. A batch of $B$
# samples drawn uniformly from $|\mathcal{B}|$ transitions holds such pairs only by chance.
# With $n$ trajectories of equal length about one pair in $n$ is positive (one in 400 with
# 400 trajectories), a share that shrinks as the data grow. `SegmentSampler` therefore draws
# $B / n_{\mathrm{seg}}$ distinct trajectories and $n_{\mathrm{seg}}$ =
# `segments_per_trajectory` time steps from each, every sample with its own history window
# $\tau_{t-k:t-1}$. The paper's implementation section says the same: "the trajectory
# segments are randomly sampled from the same trajectory" (as in TMCL,
# {cite:p}`seo2020trajectory`).
#
# We train the three methods now, or reload them: `cached_run` trains each configuration once
# per version of the code and shares it with the other chapters. Then we draw one batch from
# the RIA run's data. The training times are wall-clock seconds on the machine that trained
# each run.

# %%
runs = {}
for name in METHODS:
    result, metrics = cached_run(Config.for_scale(method=name), evaluate=True, progress=False)
    runs[name] = (result, metrics)
    print(
        f"{name:16s} trained in {result.wall_time:6.1f} s on {len(result.dataset)} transitions "
        f"from {result.dataset.n_trajectories} trajectories"
    )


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

# %% tags=["hide-input"] mystnb={"figure": {"caption": "One training batch, sample by sample. Left: pairs from the same trajectory, the positives of eqs. 2 and 6. Right: pairs from the same physical setting, the true-label oracle's positives.", "name": "fig-batch-masks"}, "image": {"alt": "Two square black-and-white matrices, samples by samples. Both show black blocks along the diagonal, one block per trajectory; the right one has a few extra off-diagonal black cells where two trajectories share a setting."}}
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
# Each sample carries its **{term}`future segment`** $\tau_{t:M}$ (defined with Algorithm 1):
# the $M$ = `future_length` transitions right after its history window. The one context
# $\hat z = g(\tau_{t-k:t-1})$ is used for all $M$ of them, each predicted one step from its
# true state (not an open-loop rollout). The prediction loss, the backward loss and the
# ACDE's states average over all $B \cdot M$ transitions; the authors' code uses $M = 5$. A
# context that must serve five later steps cannot lean on what is particular to its own
# window (a momentary velocity, a torque just applied): that is the redundant information the
# paper wants $\hat z$ to drop. With $M = 1$ (`smoke`) each context predicts only its own next
# transition; the research record measures the difference.
#
# The left matrix is block-diagonal: each block is one trajectory's samples, the positives of
# eq. 2. The right one marks pairs from the same physical setting. With many training
# settings and few trajectories per batch, few pairs of trajectories share a setting, so the
# two matrices are nearly the same. That is why, on the pendulum, most pairs that RIA must
# judge by their causal effect really do come from different settings.
#
# `compute_losses` evaluates all the terms of this batch, as `train` does at every step (here
# with the trained RIA model, and no gradient step). Two of its names are not the paper's:
# `reg` is PETS' regulariser of $\hat f$, and `acde_all` is the mean ACDE over all pairs of
# the batch, a diagnostic that is never differentiated.

# %%
with torch.no_grad():  # only to look at the values: no gradient step here
    terms = compute_losses(ria_result.model, batch, get_method("ria"), cfg)
print({k: round(float(v), 4) for k, v in terms.items()})

# %% [markdown]
# ## Which loss trains which network
#
# Each term sends gradient only to the networks its computation passes through. The relation
# loss is computed from the head's output on two contexts, the dist loss from $\hat f$'s
# predictions under two contexts. Eq. 6's weights $w$ come from the ACDE under
# `torch.no_grad`: they are a constant target (chapter 3). Rather than read this off the code,
# `gradient_flow` measures it. For every method it builds a small untrained model, draws one
# batch of pendulum data the way the trainer does, back-propagates each term of
# `compute_losses` alone, and records which networks get a nonzero gradient. The sizes do not
# change where gradients go, so it measures at the `smoke` sizes, in about a second.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "Which loss term sends gradient to which network, measured with autograd for every method: a filled cell means the term's gradient reaches the network.", "name": "fig-gradient-flow"}, "image": {"alt": "A grid with one panel per method. Rows are loss terms (prediction, regulariser, relation, dist, backward), columns are networks (encoder, dynamics model, relational head, backward model). Filled cells mark where a term's gradient reaches a network."}}
flow = gradient_flow()
fig = plot_gradient_flow(flow, title="which loss term sends gradient to which network")
plt.show()
reached = lambda method, term: networks_reached(flow, method, term)  # noqa: E731

# %% tags=["remove-cell"]
# The list below, one assertion per statement.
# The methods with an encoder: PETS has no context, known_params is given the true parameters.
_context = [
    m
    for m in flow["method"].unique()
    if get_method(m).uses_context and not get_method(m).knows_parameters
]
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
# actually comes from is measured in the research record.


# %% [markdown]
# ## Loss curves
#
# `result.losses` holds one row per epoch: the mean of each loss term over the epoch's steps.
# The dashed lines mark the start of each iteration, where new data arrive. The dotted line
# of each method's colour in the relation panel is its **base rate**, explained below.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "Loss curves of the three methods, one point per epoch: the prediction loss (eq. 1), the relation loss (eq. 2 or 6) with each method's base rate (dotted), and the dist loss. Dashed lines mark the start of each iteration.", "name": "fig-loss-curves"}, "image": {"alt": "Three line plots side by side against the epoch, one line per method in its colour. Left: prediction loss; middle: relation loss, with a dotted step line per method for its base rate; right: dist loss on a log scale. Grey dashed vertical lines mark iteration starts."}}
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
# - The prediction loss is the Gaussian NLL of eq. 1 (up to constants), so it can fall below
#   zero once the predicted variances are small. It jumps at an iteration boundary, when new
#   data arrive and the normalisers are refitted.
# - The relation losses are not comparable across methods: `no_intervention` must separate
#   *every* pair of different trajectories, `ria` must output the soft target $w$ for them,
#   and `true_label` uses other labels. Each is comparable with its own **base rate**, the
#   dotted line: the loss of a head that ignores the contexts and gives every pair the same
#   probability (Exercise 2 computes it).
# - The dist loss is the mean ACDE between contexts of one trajectory (`ria`) or one setting
#   (`true_label`), in standard deviations of the one-step state change (chapter 3). It can
#   *rise* while the contexts get better; "Why the dist loss can rise" shows why.
#
# :::{admonition} The base rate in detail
# :class: dropdown
# The best constant probability is the mean target $\bar t$ of the pairs, and its loss is the
# binary entropy $H(\bar t) = -\bar t \log \bar t - (1 - \bar t) \log(1 - \bar t)$
# (`relation_base_rates`, from batches drawn the way the trainer drew them). For eq. 2,
# $\bar t$ is the share of positive pairs, $(n_{\mathrm{seg}} - 1)/(B - 1)$ when a batch holds
# $B / n_{\mathrm{seg}}$ distinct trajectories. That base rate lies below $\log 2 \approx
# 0.69$, the loss of a head that says 0.5 to every pair; $\log 2$ is the base rate only when
# half the pairs are positive. For eq. 6, $\bar t$ also counts the soft targets $w$ of the
# other pairs, so `ria`'s base rate is higher, and even a perfect head keeps a loss above 0
# (the mean entropy of the soft targets). Its $w$ comes from the run's final model (the
# earlier models are not kept), so `ria`'s line is exact for the last iteration only.
# :::
#
# ### The relation loss against its base rate
#
# The table (open it below) gives each run's mean target and base rate per iteration; the
# lines printed above it compare each relation loss with its base rate.

# %% tags=["hide-input"]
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
# So the paper's head under eq. 2 (`no_intervention`, and `true_label` with its labels) never
# gets meaningfully below its base rate: it scores pairs no better than a constant, chapter
# 4's finding for an additive head. Read against $\log 2$, the same curves would suggest a
# head that had learned something. `ria`'s line says how far its head gets beyond a constant
# under eq. 6 in the last iteration.
#
# ### Why the dist loss can rise
#
# An ACDE is a difference between two predictions of $\hat f$ that differ only in $\hat z$.
# At initialisation $\hat f$ barely depends on $\hat z$, so *every* ACDE is close to 0, the
# dist loss included. As $\hat f$ learns to use the context (the prediction loss asks for
# it), all ACDEs grow, those between contexts of one trajectory too. The fair gauge is the
# dist loss *relative to* the mean ACDE between all pairs of the batch, which `train` logs
# beside it as `acde_all` (a diagnostic, not a loss term).

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The ria run's dist loss against the mean ACDE of all pairs (left, log scale), and their ratio (right), per epoch.", "name": "fig-dist-ratio"}, "image": {"alt": "Two line plots against the epoch, both in ria's colour. Left: the dist loss and the mean ACDE of all pairs on a log scale. Right: the dist loss divided by the mean ACDE of all pairs."}}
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
# number grows with the model's use of $\hat z$. The stored study runs (the research record's re-run,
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
#
# **Question 1 (interpretation).** A student reads the dist-loss curve, sees it rise, and
# concludes that the contexts of one trajectory drift apart during training. What in the
# outputs above contradicts this reading, and what does the rise mean instead?
# Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# The dist loss is an ACDE, and every ACDE starts near zero because the untrained $\hat f$
# barely uses $\hat z$; as $\hat f$ learns to use the context, all ACDEs grow. The fair gauge
# is the ratio of the dist loss to the mean ACDE of all pairs: in each of the 10 stored study
# runs of `ria` the dist loss ends higher than it starts while that ratio ends lower. So
# contexts of one trajectory get closer *relative to* all contexts; the rise is the model
# learning to use $\hat z$.
#
# *Grading:* full credit names the ratio (or `acde_all`) as the gauge and says that the raw
# ACDEs grow as $\hat f$ starts to depend on $\hat z$.
# :::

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
# model does. A squared error is dominated by the settings furthest out: the heavy, short
# pendulums of the last group (mass 1.6 to 1.8, length 0.2 to 0.4, chapter 1). This build's
# test error averages `cfg.eval_transitions` transitions: whole random-action episodes, dealt
# in turn to the test settings that `pick_settings` chooses from `eval_settings`. When the
# episodes do not divide evenly, the first settings get one more (the printout says how many
# each got).
#
# :::{admonition} Why the book's test errors are not on one scale
# :class: dropdown
# The research record's earlier study took its test error from one episode in each of the first ten
# test settings in list order, which leave the heaviest group out. Its re-run uses every test
# setting, in the model's normalised space. So the three test errors of the book are not on
# one scale, and a smaller number there does not mean a better model than this one.
# :::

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
# How the evaluation spreads its episodes over these settings: cfg.eval_transitions
# transitions make whole episodes, dealt to the settings in turn.
held_out_test = heldout_data(cfg, "test", seed=cfg.seed + 50_000)
episodes_per_setting = pd.Series([t.env_id for t in held_out_test.trajectories]).value_counts(
    sort=False
)
print(
    f"{len(held_out_test)} held-out test transitions = {held_out_test.n_trajectories} episodes "
    f"of {spec.episode_length} steps over {len(eval_test_ids)} settings; episodes per setting: "
    + ", ".join(f"{i}: {n}" for i, n in episodes_per_setting.items())
)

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

# Every episode lies in a setting of the table, and the episodes are dealt in turn: the
# first settings get one more episode when the count does not divide evenly.
assert set(episodes_per_setting.index) <= set(eval_test_ids)
assert episodes_per_setting.sum() == held_out_test.n_trajectories
assert episodes_per_setting.max() - episodes_per_setting.min() <= 1

# %% tags=["hide-input"] mystnb={"figure": {"caption": "One-step prediction error of the three methods on held-out episodes of the training settings (plain bars) and of the unseen test settings (hatched), log scale.", "name": "fig-one-step-errors"}, "image": {"alt": "Bar chart with two bars per method (ria, no_intervention, true_label) in the method's colour: train settings plain, test settings hatched. The y axis is the one-step mean squared error on a log scale; the test bars are far higher."}}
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
# The "test / train" column compares each model's error on the unseen settings with its error
# on the training settings; the last printed line says which models do worse on the unseen
# ones. Every test pendulum's mass and length lie outside the training ranges, so predicting
# them is extrapolation, and a squared error is dominated by the settings furthest out. One
# seed of a short run cannot tell the methods apart from chance: read the order as a first
# look, not a result. The paper's pendulum test errors (printed, RIA lowest) use a metric it
# does not fully define, so its figures and ours are not on one scale. Its ablation also
# finds that, on the pendulum, the model *without* the intervention reaches a lower error on
# the training settings yet lower returns, which it reads as over-fitting: a low training
# error alone is not the goal.
#
# ## Open-loop error curves
#
# A planner does not use the model for one step: it chains $H$ predictions. The open-loop
# curve starts from a real state, holds $\hat z$ at its value from the real history before the
# start, feeds the model its own predictions and the real actions, and records the mean squared
# error $j$ steps ahead.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "Open-loop error curves: the mean squared error j steps ahead when the model feeds on its own predictions, on the training settings (left) and the unseen test settings (right), log scale.", "name": "fig-open-loop"}, "image": {"alt": "Two line plots sharing a log-scale y axis, one line per method: the error against the steps ahead j, for the training settings on the left and the test settings on the right. Every curve rises with j; the test curves start higher."}}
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
# Errors compound: a small one-step error grows many-fold over the horizon (the factors are
# printed under the figure), and on the unseen settings the curve starts far higher. The
# first `cfg.planner.horizon` steps matter for control (next chapter): that is how far the
# planner trusts the model.
#
# :::{admonition} Why the curve's first point is not the table's one-step error
# :class: dropdown
# Both average a one-step squared error over held-out episodes, but over different
# transitions: the table over every held-out transition, the curve over a few random start
# steps of each episode that have a full history window and $h$ steps left. The research
# record ({doc}`r8_method_engineering`) measures the difference on fresh test episodes.
# :::
#
# :::{admonition} Running the paper's protocol
# :class: dropdown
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
# (returns, prediction errors, open-loop curves); `ria sweep` runs a grid of families,
# methods and seeds and skips the runs already complete. At paper scale a pendulum run takes
# hours on a CPU, most of it in MPC collection and evaluation; `--device auto` uses a GPU
# when there is one. The paper averages its returns over ten runs for RIA and three for the
# baselines.
# :::
#
# ## Exercises
#
# **Exercise 1.** In a batch of $B$ = `cfg.batch_size` samples, $n_{\mathrm{seg}}$ =
# `cfg.segments_per_trajectory` from each of $B / n_{\mathrm{seg}}$ distinct trajectories,
# what fraction of the ordered pairs $(i, j)$, $i \ne j$, are positives of eq. 2 (same
# trajectory)? Work out a formula in $B$ and $n_{\mathrm{seg}}$, evaluate it for this
# build's config, and store it in `answer_1`, a float.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # Each sample has n_seg - 1 partners in its trajectory among B - 1 others.
    B, n_seg = cfg.batch_size, cfg.segments_per_trajectory
    answer_1 = (n_seg - 1) / (B - 1)

# %%
check_form("answer_1", answer_1, kind=float, low=0.0, high=1.0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
same = batch.same_trajectory().numpy()
expected_1 = same[~np.eye(len(same), dtype=bool)].mean()
check("answer_1", answer_1, expected_1, tol=1e-9, hint="count only the pairs i != j")

# %% [markdown]
# **Exercise 2.** The base rate of eq. 2 is the loss of a head that ignores the contexts and
# gives every pair the same probability $p$. Show that the best constant is the share of
# positives $\bar t$ (your `answer_1`), then compute its loss, the binary entropy
# $H(\bar t) = -\bar t \log \bar t - (1 - \bar t) \log(1 - \bar t)$ in nats, and store it in
# `answer_2`, a float. Compare it with the dotted line of `no_intervention` in the loss
# curves, and with $\log 2$.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # The mean BCE of a constant p is -t log p - (1 - t) log(1 - p), least at p = t.
    _t = (cfg.segments_per_trajectory - 1) / (cfg.batch_size - 1)
    answer_2 = float(-_t * np.log(_t) - (1 - _t) * np.log(1 - _t))
    print(f"H = {answer_2:.3f} nats, against log 2 = {np.log(2):.3f}")

# %%
check_form("answer_2", answer_2, kind=float, low=0.0, high=float(np.log(2)))

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
# The base rate measured on batches drawn as the trainer drew them, in the last iteration
# (enough trajectories for distinct ones in every batch).
expected_2 = float(base_rates["no_intervention"]["base-rate loss"].iloc[-1])
check("answer_2", answer_2, expected_2, tol=1e-4, hint="H of the share of positives, in nats")

# %% [markdown]
# ## Summary
#
# - Algorithm 1 alternates collecting episodes in freshly drawn training settings with
#   training the encoder, the dynamics model and the relational head on all data so far;
#   `train(config)` runs it for every method, which differ only in their loss terms.
# - A batch holds several samples from each of several trajectories, so every sample has
#   positives; each context predicts its future segment of $M$ transitions.
# - Each loss term trains only the networks its computation passes through: the relation loss
#   the head and the encoder, never $\hat f$; the dist loss the encoder and $\hat f$.
# - Read a relation loss against its base rate, and the dist loss against the mean ACDE of
#   all pairs.
# - The unseen test settings are predicted far worse than the training ones, and errors
#   compound over an open-loop horizon. Book-scale comparisons between methods are only a
#   first look.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sec. 3 (losses), Sec. 4 (experiments) and the appendix
#   (Algorithm 1, training details).
# - {cite:t}`chua2018deep` (PETS): the probabilistic ensemble and its NLL.
# - {cite:t}`lee2020context` (CaDM): the protocol RIA follows.
# - {cite:t}`seo2020trajectory` (TMCL): segments sampled from one trajectory.
