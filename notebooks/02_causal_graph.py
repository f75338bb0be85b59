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
# # The causal graph: direct effects of a hidden environment
#
# **You will learn**
#
# - how the paper {cite:p}`guo2022relational` frames unsupervised dynamics generalization as a
#   causal question;
# - the causal graph of one transition, and the difference between the *direct* path
#   $Z \to S_{t+1}$ and the *indirect* paths through $S_t$ and $A_t$;
# - what the controlled direct effect ({term}`CDE`, eqs. 3-4) is, and why the paper may compute it
#   from conditional expectations, i.e. from a learned dynamics model;
# - what goes wrong when a hidden confounder links $S_t$ and $S_{t+1}$;
# - when the model's estimate $\hat z$ may replace the graph's $Z$ in eqs. 3-4, and what
#   happens when it does not determine $Z$;
# - how one CDE becomes the batch-averaged {term}`ACDE` of eq. 5.
#
# **You need** the setting of the previous chapter (a family of MDPs, a hidden factor $Z$),
# conditional expectations, and ideally a first look at causal graphs and Pearl's
# $do(\cdot)$ operator {cite:p}`pearl2000causality`. Everything here is simulated with a small
# structural causal model from `ria_core.teaching.causal`, so every claim is checked numerically.

# %% tags=["hide-input"]
# %matplotlib inline
import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import torch

from ria_core import (
    TransitionSCM,
    acde,
    cde_by_conditioning,
    cde_by_intervention,
    cde_closed_form,
    check,
    current_scale,
    draw_causal_graph,
    solutions_enabled,
    total_effect_closed_form,
)

SCALE = current_scale()
# Monte-Carlo sizes: the SCM is cheap numpy, so even "smoke" is large enough for tight errors.
N_DO = 20_000 if SCALE == "smoke" else 100_000  # samples per intervened world
N_OBS = 50_000 if SCALE == "smoke" else 200_000  # observational samples for eq. 4
N_GRID = 5 if SCALE == "smoke" else 9  # states at which the CDE curve is checked
rng = np.random.default_rng(0)
print("scale:", SCALE)

# %% [markdown]
# ## The problem: many MDPs, one hidden factor
#
# We are given $K$ training MDPs that share the state space $\mathcal{S}$ and the action space
# $\mathcal{A}$ but not their dynamics $p(s_{t+1} \mid s_t, a_t)$. The paper says the MDPs fall
# into a finite number of *environments*, all MDPs of one environment sharing one dynamics
# function; in this book each {term}`setting` (one mass and one length of the pendulum) is one
# MDP with its own dynamics, so an environment is a setting, and "same environment" pairs are
# same-setting pairs. We model the difference between environments by a factor $Z$, constant
# within an environment, and
# extend the dynamics model from $f: \mathcal{S} \times \mathcal{A} \to \mathcal{S}$ to
# $f: \mathcal{S} \times \mathcal{A} \times \mathcal{Z} \to \mathcal{S}$.
#
# Two things are *not* available: the value of $Z$ and the environment label of a trajectory.
# So $Z$ is replaced by an estimate $\hat z = g(\tau_{t-k:t-1})$ computed by the relational
# encoder from the $k$ transitions before $t$. What the method needs to know, without labels, is
# which estimates $\hat z^i, \hat z^j$ describe *the same dynamics*. The paper's answer is
# causal: two estimates belong to the same environment when they have the same **direct causal
# effect** on the next state.

# %% [markdown]
# ## The causal graph of one transition
#
# The paper's Figure 3a draws one transition as a causal graph. Arrows are causal mechanisms:
#
# - $Z \to \tau_{t-k:t-1}$ and $Z \to S_t$: the past transitions, and hence where the agent is
#   now, were produced under the environment's dynamics;
# - $Z \to A_t$ and $S_t \to A_t$: the agent acts on its state and, through the history it
#   conditions on, on information about $Z$;
# - $(S_t, A_t, Z) \to S_{t+1}$: the dynamics $f$ themselves;
# - $\tau \to \hat z$: the estimate is *computed* from the history. It is what the model gets in
#   place of $Z$ (dotted: a computation, not a physical mechanism).
#
# Shaded nodes are unobserved. The red arrow is the direct effect the method measures.

# %%
fig = draw_causal_graph()
plt.show()

# %% [markdown]
# ## Direct and indirect paths
#
# $Z$ reaches $S_{t+1}$ along several paths. The **direct** one is $Z \to S_{t+1}$ (red). The
# **indirect** ones pass through *mediators*: $Z \to S_t \to S_{t+1}$,
# $Z \to A_t \to S_{t+1}$, $Z \to S_t \to A_t \to S_{t+1}$, and those through the history.
#
# The indirect paths are a nuisance for telling environments apart. Their strength depends on
# where the trajectory happens to be and what the policy does, both of which vary within one
# environment; a mediator can amplify or cancel the effect of $Z$. The paper therefore blocks
# them by fixing the mediators and measures only the direct path, with Pearl's **controlled
# direct effect** {cite:p}`pearl2001direct` of switching the environment factor from $\hat z^i$ to
# $\hat z^j$ at a state $s_t$ and action $a_t$ (the paper writes the pair as $\hat z^j, \hat z^k$;
# the book keeps $k$ for the history length, see the notation page):
#
# \begin{align*}
# \mathrm{CDE}_{\hat z^i, \hat z^j}(s_t, a_t)
#   &= \mathbb{E}[S_{t+1} \mid do(S_t = s_t, A_t = a_t), do(Z = \hat z^i)] \\
#   &\quad - \mathbb{E}[S_{t+1} \mid do(S_t = s_t, A_t = a_t), do(Z = \hat z^j)] \tag{3}
# \end{align*}
#
# \begin{align*}
# \phantom{\mathrm{CDE}_{\hat z^i, \hat z^j}(s_t, a_t)}
#   &= \mathbb{E}[S_{t+1} \mid S_t = s_t, A_t = a_t, Z = \hat z^i] \\
#   &\quad - \mathbb{E}[S_{t+1} \mid S_t = s_t, A_t = a_t, Z = \hat z^j]. \tag{4}
# \end{align*}
#
# Eq. 3 is the definition: reach into the system, set $S_t$, $A_t$ and $Z$, and compare the
# next states. Eq. 4 only *observes*: among logged transitions with these values, compare
# the average next states. Eq. 4 is what a dynamics model $\hat f(s, a, \hat z)$ fitted to
# logged data by maximum likelihood reports; eq. 3 is what we want it to mean.

# %% [markdown]
# ## Why the do-operators can be dropped
#
# The step from eq. 3 to eq. 4 rests on two facts about the graph.
#
# 1. **Nothing points into $Z$ (or into $\hat z$ as the model sees it).** $Z$ is drawn once per
#    environment, before anything else happens, so observing $Z = z$ and setting $Z = z$ select
#    the same worlds. In the learned model $\hat f(s, a, \hat z)$, $\hat z$ is simply an input
#    that the code sets to any value it likes: feeding $\hat z^i$ *is* an
#    {term}`intervention`. (Whether the model's $\hat z$ may stand in for the graph's $Z$ at
#    all is a question of its own, answered further down.)
# 2. **No confounder between the mediators $(S_t, A_t)$ and $S_{t+1}$.** $S_t$ and $S_{t+1}$ do
#    share a cause, $Z$ (the back-door path $S_t \leftarrow Z \to S_{t+1}$), but $Z$ is in the
#    conditioning set, which blocks it. If no *other* common cause exists, then conditioning on
#    all parents of $S_{t+1}$ is the same as setting them (Pearl's rule 2 of the do-calculus,
#    {cite:p}`pearl2000causality`), and eq. 3 equals eq. 4.
#
# The second fact is an *assumption*. It holds when the observation is the full Markov state; it
# can fail under partial observability (an unobserved velocity, a gust of wind that lasts two
# steps). We now simulate both situations.

# %% [markdown]
# ## A structural causal model of one transition
#
# `TransitionSCM` implements the graph with scalar variables and Gaussian noises
# $e_\bullet \sim \mathcal{N}(0, 1)$ (the coefficients are fields of the dataclass):
#
# $$
# \begin{aligned}
# S_t &= c_{sz} Z + c_{su} U + \sigma_s e_S, \\
# A_t &= \pi_s S_t + \pi_z Z + \sigma_a e_A, \\
# S_{t+1} &= b_s S_t + b_a A_t + b_z Z + b_{sz} S_t Z + b_u U + \sigma e_{t+1},
# \end{aligned}
# $$
#
# with the hidden confounder $U \sim \mathcal{N}(0, 1)$ active only when `confounded=True`. The
# product $b_{sz} S_t Z$ makes the direct effect of $Z$ depend on the state:
# $\mathrm{CDE}(s) = (b_z + b_{sz} s)(z^i - z^j)$. $Z$ takes one of four values, one per
# environment, as in the paper's finite set of dynamics functions.
#
# Observationally, the environments visit different states ($Z \to S_t$) and act differently
# ($Z \to A_t$), so a naive comparison of next states across environments mixes all paths.

# %%
LEVELS = (-1.0, -0.5, 0.5, 1.0)
scm = TransitionSCM(z_levels=LEVELS)
obs = scm.sample(4000, rng)

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
for z in LEVELS:
    mask = obs["Z"] == z
    axes[0].hist(obs["S"][mask], bins=40, histtype="step", density=True, label=f"Z = {z:+.1f}")
    axes[1].scatter(obs["S"][mask], obs["S_next"][mask], s=3, alpha=0.4, label=f"Z = {z:+.1f}")
axes[0].set(title="environments visit different states", xlabel="$s_t$", ylabel="density")
axes[1].set(title="and move on differently", xlabel="$s_t$", ylabel="$s_{t+1}$")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# "Environments visit different states": the mean state moves by more than 0.2 between levels.
state_means = [obs["S"][obs["Z"] == z].mean() for z in LEVELS]
assert min(np.abs(np.diff(state_means))) > 0.2, state_means

# %% [markdown]
# ## Intervening versus conditioning
#
# Take the environments $z^i = 1$ and $z^j = -1$ and the point $(s_t, a_t) = (0.5, -0.3)$.
# Three numbers should agree when there is no confounder:
#
# - `cde_by_intervention`: eq. 3 literally, by sampling the two worlds
#   $do(S_t = s_t, A_t = a_t, Z = z)$ and subtracting the means;
# - `cde_by_conditioning`: eq. 4 from *observational* samples. With `method="regression"` it
#   fits $S_{t+1}$ on $(1, S_t, A_t, Z, S_t Z)$ by least squares. This model class contains the
#   true conditional mean of this SCM, so the fit adds no modelling bias (for a general
#   non-linear system you would need a flexible model, which is exactly what the dynamics
#   network is). `method="knn"` averages the nearest observational neighbours instead: no model,
#   but more noise and a little smoothing bias;
# - `cde_closed_form`: the exact value.

# %%
s0, a0, zi, zj = 0.5, -0.3, 1.0, -1.0


def report(model: TransitionSCM) -> dict[str, tuple[float, float]]:
    """Print eq. 3 and eq. 4 for ``model`` at (s0, a0), with standard errors; return them as
    ``{estimator: (value, standard error)}``."""
    do_est, do_se = cde_by_intervention(model, s0, a0, zi, zj, N_DO, rng, return_se=True)
    data = model.sample(N_OBS, rng)
    reg, reg_se = cde_by_conditioning(model, s0, a0, zi, zj, data=data, return_se=True)
    knn, knn_se = cde_by_conditioning(
        model, s0, a0, zi, zj, data=data, method="knn", return_se=True
    )
    print(f"  closed form, eq. 3    {cde_closed_form(model, s0, a0, zi, zj):+.3f}")
    print(f"  by intervention       {do_est:+.3f} +- {do_se:.3f}")
    print(f"  by conditioning (OLS) {reg:+.3f} +- {reg_se:.3f}")
    print(f"  by conditioning (kNN) {knn:+.3f} +- {knn_se:.3f}")
    return {"do": (do_est, do_se), "ols": (reg, reg_se), "knn": (knn, knn_se)}


print("no confounder:")
plain = report(scm)

# %% tags=["remove-cell"]
exact = cde_closed_form(scm, s0, a0, zi, zj)
for name in ("do", "ols"):
    value, se = plain[name]
    assert abs(value - exact) < 4 * se + 1e-3, (name, value, se, exact)
# kNN: the noisiest, and off by at most its small smoothing bias (a few per cent).
assert plain["knn"][1] > max(plain["do"][1], plain["ols"][1]), plain
assert abs(plain["knn"][0] - exact) < 0.1 * abs(exact), plain

# %% [markdown]
# The estimates agree within a few standard errors (the "$\pm$" values; the kNN one is the
# noisiest, and its $\pm$ ignores its small smoothing bias). The same holds at
# every state: below, eq. 3 by intervention (points with two-standard-error bars) and eq. 4 by
# conditioning (crosses) trace the same line $(b_z + b_{sz} s)(z^i - z^j)$. The right panel
# adds the confounder $U$, which we turn to next.
#
# Eq. 4 also needs data near each query point (*positivity*): at $s_t = 1.5$ there are few
# transitions from the environment $z = -1$, which mostly lives around $s_t = -0.8$. The
# regression reaches there safely only because its model class is right; a learned dynamics
# model queried far from its data has no such guarantee. This is one reason the paper takes the
# states of eq. 5 from the data instead of sampling them uniformly.

# %%
scm_u = dataclasses.replace(scm, confounded=True)
grid = np.linspace(-1.5, 1.5, N_GRID)

fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
curves = {}
for ax, model, title in ((axes[0], scm, "no confounder"), (axes[1], scm_u, "hidden U")):
    data = model.sample(N_OBS, rng)
    do_pts = [cde_by_intervention(model, s, a0, zi, zj, N_DO, rng, return_se=True) for s in grid]
    cond = [cde_by_conditioning(model, s, a0, zi, zj, data=data) for s in grid]
    dense = np.linspace(grid[0], grid[-1], 100)
    ax.plot(dense, cde_closed_form(model, dense, a0, zi, zj), "k-", label="eq. 3, exact")
    ax.plot(
        dense,
        cde_closed_form(model, dense, a0, zi, zj, kind="observational"),
        "--",
        color="tab:orange",
        label="eq. 4, exact",
    )
    ax.errorbar(
        grid,
        [v for v, _ in do_pts],
        yerr=[2 * se for _, se in do_pts],
        fmt="o",
        color="k",
        label="by intervention",
    )
    ax.plot(grid, cond, "x", color="tab:orange", ms=9, mew=2, label="by conditioning")
    ax.set(title=title, xlabel="state $s_t$")
    curves[title] = (model, do_pts, np.array(cond))
axes[0].set_ylabel(r"CDE$_{z^i, z^j}(s_t, a_t)$")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# Both panels: intervention on eq. 3 (within 4 standard errors), conditioning on eq. 4 (within
# 0.05); without U the two lines coincide, with U they are far apart.
for title, (model, do_pts, cond) in curves.items():
    line = cde_closed_form(model, grid, a0, zi, zj)
    observational = cde_closed_form(model, grid, a0, zi, zj, kind="observational")
    for (value, se), exact_value in zip(do_pts, line, strict=True):
        assert abs(value - exact_value) < 4 * se + 1e-3, (title, value, se, exact_value)
    assert np.abs(cond - observational).max() < 0.05, (title, cond, observational)
assert np.abs(curves["no confounder"][2] - cde_closed_form(scm, grid, a0, zi, zj)).max() < 0.05
assert np.abs(curves["hidden U"][2] - cde_closed_form(scm_u, grid, a0, zi, zj)).min() > 0.3

# Positivity: the environment z = -1 lives around s = -0.8, with few states near s = 1.5.
# Its own generator, so that the cells after this one draw what they drew before it existed.
states_minus = scm.sample(N_OBS, np.random.default_rng(1), do={"Z": -1.0})["S"]
assert abs(np.mean(states_minus) + 0.8) < 0.1, np.mean(states_minus)
assert np.mean(np.abs(states_minus - 1.5) < 0.1) < 0.01

# %% [markdown]
# ## When a hidden confounder breaks the equality
#
# Now let a hidden $U$ push both $S_t$ and $S_{t+1}$ (dashed below). Intervening still measures
# the direct effect: $do(S_t = s_t)$ cuts $U \to S_t$, and $U$ merely adds noise to $S_{t+1}$.
# Conditioning does not. The graph has the path $Z \to S_t \leftarrow U \to S_{t+1}$, and $S_t$
# is a **collider** on it: conditioning on a collider opens the path. Among transitions that
# reached the same $s_t$, those from an environment with larger $Z$ needed a smaller push from
# $U$ to get there ("explaining away"), and a smaller $U$ also lowers $S_{t+1}$. So eq. 4
# attributes part of $U$'s effect to $Z$.
#
# For this SCM the bias is exact:
# $\mathbb{E}[U \mid s, a, z] = \kappa (s - c_{sz} z)$ with
# $\kappa = c_{su} / (c_{su}^2 + \sigma_s^2)$, so eq. 4 falls short of eq. 3 by
# $b_u \kappa\, c_{sz} (z^i - z^j)$: zero when there is no confounder ($b_u = 0$ or $c_{su} = 0$)
# and also when $Z$ does not act on $S_t$ ($c_{sz} = 0$), as Exercise 3 checks.

# %%
fig = draw_causal_graph(confounded=True)
plt.show()
print("with the hidden confounder U:")
confounded = report(scm_u)
bias = cde_closed_form(scm_u, s0, a0, zi, zj, kind="observational") - cde_closed_form(
    scm_u, s0, a0, zi, zj
)
print(f"  exact bias of eq. 4   {bias:+.3f}")

# %% tags=["remove-cell"]
# Intervening still finds eq. 3; conditioning (OLS) lands on eq. 3 plus the exact bias.
exact_u = cde_closed_form(scm_u, s0, a0, zi, zj)
assert abs(confounded["do"][0] - exact_u) < 4 * confounded["do"][1] + 1e-3, confounded
assert abs(confounded["ols"][0] - (exact_u + bias)) < 4 * confounded["ols"][1] + 1e-3
assert abs(bias) > 100 * confounded["ols"][1], (bias, confounded)

# %% [markdown]
# :::{note}
# The bias is not a finite-sample effect: more data only makes the wrong number more precise.
# It is also invisible in the data alone; only the graph (or an experiment) reveals it. This is
# what the paper's assumption "no confounder between $(S_t, A_t)$ and $S_{t+1}$" buys: the right
# to read a dynamics model fitted to logged transitions as a causal model.
# :::

# %% [markdown]
# ## When the model's $\hat z$ may stand in for $Z$
#
# Eqs. 3 and 4 put the estimate where the graph has the environment factor: $Z = \hat z^i$.
# But $\hat z = g(\tau_{t-k:t-1})$ is not $Z$. It is a function of the history, which $Z$
# caused ($Z \to \tau \to \hat z$), and in the real system nothing listens to it: setting
# $\hat z$ moves no pendulum. What the method computes is the controlled direct effect in the
# *model*, where $\hat f$ is the mechanism of the next state and $\hat z$ one of its inputs:
#
# $$
# \mathrm{CDE}^{\hat f}_{\hat z^i, \hat z^j}(s_t, a_t)
#   = \hat f(s_t, a_t, \hat z^i) - \hat f(s_t, a_t, \hat z^j).
# $$
#
# In the model this is eq. 3 with no assumption at all: the code sets $s_t$, $a_t$ and feeds
# $\hat z^i$, which is $do(S_t = s_t, A_t = a_t)$ and $do(\hat z = \hat z^i)$ on the direct
# path. The question is when it equals the world's direct effect between the environments the
# two contexts came from, $\mathrm{CDE}_{z^i, z^j}(s_t, a_t)$ of eq. 3 with the true $Z$. It
# does when:
#
# 1. **$\hat f$ is the causal mechanism, up to a relabelling of $Z$.** There is a map
#    $z \mapsto \hat z(z)$, one context per environment, with
#    $\hat f(s, a, \hat z(z)) = \mathbb{E}[S_{t+1} \mid do(S_t = s, A_t = a), do(Z = z)]$ at
#    the states and actions the ACDE averages over. A model fitted by maximum likelihood
#    estimates $\mathbb{E}[S_{t+1} \mid s, a, \hat z]$, eq. 4 with $\hat z$ in place of $Z$, and
#    that is the mechanism when
#    - (a) **$\hat z$ determines $Z$**: every history of one environment gives the same
#      $\hat z$ (what the {term}`dist loss` asks for), and different environments different
#      ones. Then conditioning on $\hat z$ is conditioning on $Z$, which blocks the back-door path
#      $S_t \leftarrow Z \to S_{t+1}$, and eq. 4 with $\hat z$ is eq. 4 with $Z$;
#    - (b) **no confounder between $(S_t, A_t)$ and $S_{t+1}$** (the section above), so that
#      eq. 4 is eq. 3;
#    - (c) **positivity**: the data hold that environment's transitions near $(s, a)$, or
#      $\hat f$ extrapolates correctly to it.
# 2. **$\hat z$ enters only through $\hat f$'s direct input.** The mediators are held at the
#    data's $s_t$ and $a_t$, so in the model no path leads from $\hat z$ to $S_{t+1}$ through
#    $S_t$ or $A_t$. (In the agent one does: the planner chooses actions from $\hat z$. The ACDE
#    never runs the planner.)
#
# If (a) fails, because $\hat z$ varies within an environment or carries something of the
# window itself, then $\mathbb{E}[S_{t+1} \mid s, a, \hat z]$ averages the mechanism over the
# environments that $\hat z$ leaves possible, weighted by how likely each is *given* $s$: with
# $Z$ not pinned down, $S_t$ says something about it, and the back-door path is open again. The
# model's CDE is then not the environments' direct effect. The method depends on this: the
# ACDE measures what it should to the extent that the encoder already represents $Z$, which the
# prediction loss and the dist loss push it towards.
#
# The SCM shows both cases. We fit eq. 4 by regression as before, on the same observational
# data, but with a column $\hat z$ in place of $Z$: $Z$ itself; an ideal encoder that relabels
# the environments, $\hat z = 2Z + 1$ (one value per environment); and a noisy encoder,
# $\hat z = Z + \varepsilon$ with $\varepsilon \sim \mathcal{N}(0, 0.5^2)$ drawn afresh for every
# transition. Each is queried at the contexts that stand for $z^i = 1$ and $z^j = -1$ ($3$ and
# $-1$ for the relabelling).

# %%
# Its own generator, so that the cells after this one draw what they drew before it existed.
rng_hat = np.random.default_rng(2)
data_hat = scm.sample(N_OBS, rng_hat)
noise = 0.5 * rng_hat.standard_normal(N_OBS)
encoders = {  # name: (z_hat of every observed transition, the queries standing for zi and zj)
    "Z itself": (data_hat["Z"], (zi, zj)),
    "ideal encoder, 2 Z + 1": (2 * data_hat["Z"] + 1, (2 * zi + 1, 2 * zj + 1)),
    "noisy encoder, Z + noise": (data_hat["Z"] + noise, (zi, zj)),
}
exact_hat = cde_closed_form(scm, s0, a0, zi, zj)
hat_cde = {}
print(f"  eq. 3 with the true Z     {exact_hat:+.3f}")
for name, (z_hat, (q_i, q_j)) in encoders.items():
    hat_data = dict(data_hat, Z=z_hat)  # the regression sees z_hat where the graph has Z
    hat_cde[name] = cde_by_conditioning(scm, s0, a0, q_i, q_j, data=hat_data, return_se=True)
    print(f"  eq. 4 on {name:24s} {hat_cde[name][0]:+.3f} +- {hat_cde[name][1]:.3f}")

# %% tags=["remove-cell"]
# Z itself and the relabelling recover eq. 3 (within 4 standard errors); the noisy encoder
# falls short of it by more than a fifth, far beyond its standard error.
for _name in ("Z itself", "ideal encoder, 2 Z + 1"):
    _value, _se = hat_cde[_name]
    assert abs(_value - exact_hat) < 4 * _se + 1e-3, (_name, hat_cde[_name], exact_hat)
_value, _se = hat_cde["noisy encoder, Z + noise"]
assert exact_hat - _value > 0.2 * abs(exact_hat) and exact_hat - _value > 50 * _se, hat_cde

# %% [markdown]
# A context that relabels the environments serves as well as $Z$: condition (a) holds, and the
# regression recovers eq. 3. The noisy context does not: the same regression, on the same
# transitions, reports a direct effect well short of eq. 3, although nothing about the system
# changed. By the argument above: given the noisy $\hat z$, $Z$ is not pinned down, so the
# regression's conditional mean mixes environments, and $S_t$, which carries information about
# $Z$, re-opens the back-door path. So the ACDE of a learned model is a distance between
# environments only as far as its contexts already separate them.

# %% [markdown]
# ## From one CDE to the ACDE (eq. 5)
#
# The direct effect depends on the state (the slope of the lines above), so the paper averages
# its magnitude over states. To stay close to the training distribution it does not sample
# states uniformly but takes $n_{\mathrm{acde}}$ states and actions of the current mini-batch
# (the paper takes all $N$ of them; the notation page says why the book writes
# $n_{\mathrm{acde}}$, and $n$ for the state index):
#
# $$
# \mathrm{ACDE}_{\hat z^i, \hat z^j}
#   = \frac{1}{n_{\mathrm{acde}}} \sum_{n=1}^{n_{\mathrm{acde}}}
#     \left| \mathrm{CDE}_{\hat z^i, \hat z^j}(s_t^n, a_t^n) \right|.
# \tag{5}
# $$
#
# With eq. 4, each CDE is a difference of two model predictions, so the ACDE between every
# pair of contexts needs only forward passes of $\hat f$. `ria_core.method.intervention.acde`
# computes that matrix for any `mean_fn(obs, act, z)`. Here we hand it the *true* mechanism of the
# SCM (`scm.as_mean_fn()`) and a batch of observed states, and get the distances between the four
# environments; the next chapter feeds it the learned model and the estimated $\hat z$.

# %%
batch = scm.sample(256, rng)
obs_t = torch.tensor(batch["S"][:, None])
act_t = torch.tensor(batch["A"][:, None])
z_t = torch.tensor(LEVELS, dtype=torch.float64)[:, None]
d = acde(scm.as_mean_fn(), obs_t, act_t, z_t)

fig, ax = plt.subplots(figsize=(4.2, 3.6))
im = ax.imshow(d.numpy(), cmap="viridis")
labels = [f"{z:+.1f}" for z in LEVELS]
ax.set(xticks=range(4), yticks=range(4), xticklabels=labels, yticklabels=labels)
ax.set(xlabel="$z^j$", ylabel="$z^i$", title="ACDE between environments (eq. 5)")
for i in range(4):
    for j in range(4):
        color = "w" if d[i, j] < 0.6 * d.max() else "k"  # legible on dark and light cells
        ax.text(j, i, f"{d[i, j]:.2f}", ha="center", va="center", color=color, fontsize=8)
fig.colorbar(im, ax=ax, label="ACDE: mean |CDE| (units of $S_{t+1}$)")
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# Zero diagonal, symmetric, and larger for every larger gap |z^i - z^j| within a row.
d_np = d.numpy()
assert np.abs(np.diag(d_np)).max() < 1e-9 and np.allclose(d_np, d_np.T)
gaps = np.abs(np.subtract.outer(LEVELS, LEVELS))
for row, gap in zip(d_np, gaps, strict=True):
    for a in range(4):
        for b in range(4):
            if gap[a] < gap[b]:
                assert row[a] < row[b], (row, gap)

# %% [markdown]
# The ACDE is zero on the diagonal (same environment), symmetric, and grows with $|z^i - z^j|$:
# a distance between environments that looks only at the direct path. In the method, the
# contexts are estimates $\hat z$ from single trajectories; two trajectories of one environment
# should then be at ACDE close to 0, however different their states and actions were.

# %% [markdown]
# ## Exercises
#
# ### Exercise 1: the CDE by hand
#
# From the structural equation of $S_{t+1}$, compute the direct effect of switching from
# $z^j = 0.5$ to $z^i = 1.0$ at $s_t = -1$, $a_t = 0$, for the unconfounded `scm`. Use the
# fields `scm.next_z` ($b_z$) and `scm.next_sz` ($b_{sz}$). Store it in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # Only the Z terms of S_{t+1} change when S_t and A_t are held fixed.
    answer_1 = (scm.next_z + scm.next_sz * -1.0) * (1.0 - 0.5)

# %%
expected_1 = cde_closed_form(scm, -1.0, 0.0, 1.0, 0.5)
if check("answer_1", answer_1, expected_1, hint="which terms of S_{t+1} contain Z?"):
    print(f"CDE = {answer_1:.3f}")

# %% [markdown]
# ### Exercise 2: the total effect
#
# The *total* effect lets the mediators move: $\mathbb{E}[S_{t+1} \mid do(Z = 1)] -
# \mathbb{E}[S_{t+1} \mid do(Z = -1)]$. Estimate it for `scm` by sampling
# (`scm.sample(n, rng, do={"Z": ...})`, use $n = 100\,000$) and store it in `answer_2`. Is it
# larger or smaller than the direct effect at $s_t = 0$, $(b_z)(1 - (-1)) = 1.4$? Which path
# makes the difference?

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    world_j = scm.sample(100_000, rng, do={"Z": 1.0})["S_next"]
    world_k = scm.sample(100_000, rng, do={"Z": -1.0})["S_next"]
    answer_2 = world_j.mean() - world_k.mean()
    # Larger: Z -> S_t -> S_{t+1} adds next_s * state_z per unit of Z; the policy's two routes into
    # A_t cancel in this SCM (policy_s * state_z + policy_z = 0).

# %%
expected_2 = total_effect_closed_form(scm, 1.0, -1.0)
hint_2 = 'the mean of S_next under do={"Z": 1.0} minus its mean under do={"Z": -1.0}'
if check("answer_2", answer_2, expected_2, tol=0.05, hint=hint_2):
    print(f"total effect {answer_2:.3f} vs direct effect 1.4 at s = 0")

# %% [markdown]
# ### Exercise 3: close the collider path
#
# The confounded bias needs the path $Z \to S_t \leftarrow U \to S_{t+1}$. Build a confounded
# SCM in which $Z$ does not act on $S_t$ (`dataclasses.replace(scm_u, state_z=0.0)`), estimate
# eq. 4 at $(s_0, a_0, z^i, z^j)$ with `cde_by_conditioning` (use `N_OBS` samples) and store it
# in `answer_3`. It should now match the interventional value, although $U$ is still there.

# %%
answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    no_collider = dataclasses.replace(scm_u, state_z=0.0)
    answer_3 = cde_by_conditioning(no_collider, s0, a0, zi, zj, N_OBS, rng)

# %%
expected_3 = cde_closed_form(dataclasses.replace(scm_u, state_z=0.0), s0, a0, zi, zj)
hint_3 = "cde_by_conditioning on the SCM with state_z=0.0, at (s0, a0, zi, zj), N_OBS samples"
if check("answer_3", answer_3, expected_3, tol=0.05, hint=hint_3):
    print(f"eq. 4 = {answer_3:.3f} = eq. 3 once Z no longer acts on S_t")

# %% [markdown]
# ## Summary
#
# - The paper models one transition as a causal graph in which the hidden environment factor
#   $Z$ reaches $S_{t+1}$ directly and through the mediators $S_t$ and $A_t$.
# - Environments are compared by the **controlled direct effect** (eq. 3): fix $S_t$ and $A_t$,
#   switch $Z$, compare the next states. Indirect paths, which vary within an environment, are
#   blocked.
# - Because nothing points into $Z$ and no confounder links $(S_t, A_t)$ and $S_{t+1}$, eq. 3
#   equals the conditional-expectation form eq. 4, which a learned model $\hat f(s, a, \hat z)$
#   computes. The simulation confirms the equality up to Monte-Carlo error.
# - With a hidden confounder, conditioning on the collider $S_t$ biases eq. 4, with no warning
#   from the data.
# - The model's $\hat z$ may replace $Z$ when the learned $\hat f$ is the causal mechanism up to
#   a relabelling of $Z$ (in particular, $\hat z$ determines the environment), the mediators are
#   held at the data's values, and the data cover the queried states. A context that mixes
#   environments re-opens the back-door path through $S_t$, and the model's CDE is no longer
#   the environments' direct effect.
# - Averaging $|\mathrm{CDE}|$ over the states of a batch gives the ACDE (eq. 5), a distance
#   between contexts; `ria_core.method.intervention.acde` computes it, and the next chapter turns it
#   into similarity weights.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sections 3.1 and 3.4, Figure 3.
# - {cite:t}`pearl2001direct`: the controlled direct effect.
# - {cite:t}`pearl2000causality`: the do-calculus; rule 2.
# - {cite:t}`pearl2016causal`: back-door paths, colliders.
