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
# RIA decides which contexts describe the same dynamics by a causal test. It swaps two contexts
# in the model and asks how much the predicted next state changes. This chapter explains that
# test: the causal graph of one transition, the *controlled direct effect* ({term}`CDE`), why a
# learned model may compute it, when it may not, and how it becomes the distance {term}`ACDE`.
# A small simulated system checks every claim numerically.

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
    cde_estimates,
    chapter_card,
    check,
    check_form,
    current_scale,
    draw_causal_graph,
    format_cde_estimates,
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

# %% tags=["remove-input"]
chapter_card("02_causal_graph")

# %% [markdown]
# **Core:** the causal graph, direct and indirect paths, intervening versus conditioning, and the
# ACDE (eq. 5). On a first reading you can skip the collapsed derivations and skim the hidden
# confounder and the section on when $\hat z$ may stand in for $Z$.
#
# **You need** the previous chapter (a family of MDPs, a hidden factor $Z$) and conditional
# expectations. A first look at causal graphs and Pearl's $do(\cdot)$ operator helps
# {cite:p}`pearl2000causality`.

# %% [markdown]
# ## The problem: many MDPs, one hidden factor
#
# The training MDPs share states and actions but not dynamics. In this book each
# {term}`setting` (one mass and one length) is one *environment*. A factor $Z$, constant within
# an environment, describes the difference, so the model becomes $f(s, a, z)$. Neither $Z$ nor
# the environment label is available. $Z$ is replaced by an estimate
# $\hat z = g(\tau_{t-k:t-1})$ from the $k$ transitions before $t$. Two estimates belong together,
# the paper answers, when they have the same **direct causal effect** on the next state.
#
# ## The causal graph of one transition
#
# The paper's Figure 3a draws one transition as a causal graph
# ({numref}`fig-causal-graph`). Arrows are causal mechanisms:
#
# - $Z \to \tau_{t-k:t-1}$ and $Z \to S_t$: the past, and hence the current state, were produced
#   under the environment's dynamics;
# - $Z \to A_t$ and $S_t \to A_t$: the agent acts on its state and on what its history says
#   about $Z$;
# - $(S_t, A_t, Z) \to S_{t+1}$: the dynamics $f$ themselves;
# - $\tau \to \hat z$: the estimate is *computed* from the history (dotted: a computation, not a
#   physical mechanism).

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The causal graph of one transition (the paper's Figure 3a). Shaded nodes are unobserved; the red arrow is the direct effect the method measures; the dotted arrow is the encoder's computation of the estimate from the history.", "name": "fig-causal-graph"}, "image": {"alt": "Causal graph with nodes Z, the history tau, the estimate z-hat, S_t, A_t and S_t+1. Z points to tau, S_t, A_t and S_t+1; S_t points to A_t and S_t+1; A_t points to S_t+1; tau points to z-hat with a dotted arrow. The arrow from Z to S_t+1 is red."}}
fig = draw_causal_graph()
plt.show()

# %% [markdown]
# ## Direct and indirect paths
#
# $Z$ reaches $S_{t+1}$ along several paths. The **direct** one is $Z \to S_{t+1}$ (red). The
# **indirect** ones pass through *mediators*, for example $Z \to S_t \to S_{t+1}$ and
# $Z \to A_t \to S_{t+1}$. Their strength depends on where the trajectory happens to be and what
# the policy does. Both vary within one environment, so they blur the comparison.
#
# The paper therefore fixes the mediators and measures only the direct path. That is Pearl's
# **controlled direct effect** {cite:p}`pearl2001direct` of switching the factor from
# $\hat z^i$ to $\hat z^j$ at a state $s_t$ and action $a_t$:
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
# (The paper writes the pair as $\hat z^j, \hat z^k$; the book keeps $k$ for the history length.)
# Eq. 3 is the definition: reach into the system, set $S_t$, $A_t$ and $Z$, compare the next
# states. Eq. 4 only *observes*: among logged transitions with these values, compare the average
# next states. A dynamics model fitted to logged data reports eq. 4; eq. 3 is what we want it to
# mean.
#
# ## Why the do-operators can be dropped
#
# Eq. 3 equals eq. 4 under two facts about the graph:
#
# 1. **Nothing points into $Z$.** $Z$ is drawn once per environment, before anything else, so
#    observing $Z = z$ and setting it select the same worlds. In the model, $\hat z$ is an input
#    the code sets freely: feeding $\hat z^i$ *is* an {term}`intervention`.
# 2. **No confounder between $(S_t, A_t)$ and $S_{t+1}$.** Their common cause $Z$ is in the
#    conditioning set, which blocks the back-door path $S_t \leftarrow Z \to S_{t+1}$. With no
#    *other* common cause, conditioning on all parents of $S_{t+1}$ equals setting them (rule 2
#    of the do-calculus {cite:p}`pearl2000causality`).
#
# The second fact is an *assumption*. It holds when the observation is the full Markov state. It
# can fail under partial observability, for example an unobserved gust of wind that lasts two
# steps. We now simulate both cases.
#
# ## A structural causal model of one transition
#
# `TransitionSCM` implements the graph with scalar variables. Its state-dependent direct effect
# is $\mathrm{CDE}(s) = (b_z + b_{sz} s)(z^i - z^j)$, and $Z$ takes one of four values, one per
# environment. The environments visit different states and move on differently
# ({numref}`fig-scm-environments`), so a naive comparison across environments mixes all paths.
#
# :::{admonition} The SCM's equations
# :class: dropdown
# With Gaussian noises $e_\bullet \sim \mathcal{N}(0, 1)$ (the coefficients are fields of the
# dataclass):
#
# $$
# \begin{aligned}
# S_t &= c_{sz} Z + c_{su} U + \sigma_s e_S, \\
# A_t &= \pi_s S_t + \pi_z Z + \sigma_a e_A, \\
# S_{t+1} &= b_s S_t + b_a A_t + b_z Z + b_{sz} S_t Z + b_u U + \sigma e_{t+1}.
# \end{aligned}
# $$
#
# The hidden confounder $U \sim \mathcal{N}(0, 1)$ is active only when `confounded=True`. The
# product $b_{sz} S_t Z$ makes the direct effect depend on the state.
# :::

# %% tags=["hide-input"] mystnb={"figure": {"caption": "Observational samples of the SCM, one colour per environment (value of Z). Left: the distribution of the state each environment visits. Right: next state against state.", "name": "fig-scm-environments"}, "image": {"alt": "Left: four overlapping density curves of the state, shifted from left to right as Z grows from -1 to +1. Right: a scatter of next state against state in four colours, each environment forming its own band with its own slope."}}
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
# Take the environments $z^i = 1$ and $z^j = -1$ at the point $(s_t, a_t) = (0.5, -0.3)$.
# `cde_estimates` computes the direct effect four ways:
#
# - the exact value of eq. 3 (`cde_closed_form`);
# - eq. 3 literally, by sampling the two worlds $do(S_t = s_t, A_t = a_t, Z = z)$
#   (`cde_by_intervention`);
# - eq. 4 from *observational* samples (`cde_by_conditioning`), by least squares on
#   $(1, S_t, A_t, Z, S_t Z)$ ("OLS"), and by averaging the nearest neighbours ("kNN").
#
# Without a confounder, all four should agree.

# %%
s0, a0, zi, zj = 0.5, -0.3, 1.0, -1.0
plain = cde_estimates(scm, s0, a0, zi, zj, N_DO, N_OBS, rng)
print("no confounder:")
print(format_cde_estimates(plain))

# %% tags=["remove-cell"]
exact = cde_closed_form(scm, s0, a0, zi, zj)
for name in ("do", "ols"):
    value, se = plain[name]
    assert abs(value - exact) < 4 * se + 1e-3, (name, value, se, exact)
# kNN: the noisiest, and off by at most its small smoothing bias (a few per cent).
assert plain["knn"][1] > max(plain["do"][1], plain["ols"][1]), plain
assert abs(plain["knn"][0] - exact) < 0.1 * abs(exact), plain

# %% [markdown]
# The estimates agree within a few standard errors (the "$\pm$" values). kNN is the noisiest, and
# its $\pm$ ignores its small smoothing bias. The regression has no modelling bias here: its
# terms are exactly those of the SCM's conditional mean. A general system would need a flexible
# model, which is what the dynamics network is.
#
# The agreement holds at every state. In the left panel of {numref}`fig-cde-curves`, eq. 3 by
# intervention (points) and eq. 4 by conditioning (crosses) trace the same line
# $(b_z + b_{sz} s)(z^i - z^j)$. The right panel adds the confounder $U$, which we turn to next.
#
# :::{admonition} Positivity: eq. 4 needs data near each query point
# :class: dropdown
# At $s_t = 1.5$ there are few transitions from the environment $z = -1$, which mostly lives
# around $s_t = -0.8$. The regression reaches there safely only because its model class is
# right. A learned dynamics model queried far from its data has no such guarantee. This is one
# reason the paper takes the states of eq. 5 from the data instead of sampling them uniformly.
# :::

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The direct effect of switching Z from -1 to 1, against the state. Black: eq. 3 (line exact, points by intervention with two-standard-error bars). Orange: eq. 4 (dashed line exact, crosses by conditioning). Left without a confounder, right with the hidden confounder U.", "name": "fig-cde-curves"}, "image": {"alt": "Two panels sharing the vertical axis. Left: the black line, the black points, the orange dashed line and the orange crosses all lie on one straight rising line. Right: the black points follow the black line, but the orange crosses follow the orange dashed line, which lies clearly below it."}}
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
# Now let a hidden $U$ push both $S_t$ and $S_{t+1}$ (dashed in {numref}`fig-causal-graph-u`).
# Intervening still measures the direct effect: $do(S_t = s_t)$ cuts $U \to S_t$. Conditioning
# does not. On the path $Z \to S_t \leftarrow U \to S_{t+1}$, $S_t$ is a **collider**, and
# conditioning on a collider opens the path. Among transitions that reached the same $s_t$, those
# with a larger $Z$ needed a smaller push from $U$ ("explaining away"). A smaller $U$ also lowers
# $S_{t+1}$, so eq. 4 attributes part of $U$'s effect to $Z$.
#
# :::{admonition} The exact bias in this SCM
# :class: dropdown
# Here $\mathbb{E}[U \mid s, a, z] = \kappa (s - c_{sz} z)$ with
# $\kappa = c_{su} / (c_{su}^2 + \sigma_s^2)$. So eq. 4 falls short of eq. 3 by
# $b_u \kappa\, c_{sz} (z^i - z^j)$. The bias is zero without a confounder ($b_u = 0$ or
# $c_{su} = 0$), and also when $Z$ does not act on $S_t$ ($c_{sz} = 0$), as Exercise 3 checks.
# :::

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The causal graph with a hidden confounder U (dashed) of the state and the next state.", "name": "fig-causal-graph-u"}, "image": {"alt": "The causal graph of the earlier figure with one more unobserved node U, with dashed arrows into S_t and S_t+1."}}
fig = draw_causal_graph(confounded=True)
plt.show()
confounded = cde_estimates(scm_u, s0, a0, zi, zj, N_DO, N_OBS, rng)
bias = cde_closed_form(scm_u, s0, a0, zi, zj, kind="observational") - confounded["exact"][0]
print("with the hidden confounder U:")
print(format_cde_estimates(confounded))
print(f"  exact bias of eq. 4   {bias:+.3f}")

# %% tags=["remove-cell"]
# Intervening still finds eq. 3; conditioning (OLS) lands on eq. 3 plus the exact bias.
exact_u = cde_closed_form(scm_u, s0, a0, zi, zj)
assert abs(confounded["do"][0] - exact_u) < 4 * confounded["do"][1] + 1e-3, confounded
assert abs(confounded["ols"][0] - (exact_u + bias)) < 4 * confounded["ols"][1] + 1e-3
assert abs(bias) > 100 * confounded["ols"][1], (bias, confounded)

# %% [markdown]
# The bias is not a finite-sample effect: more data only makes the wrong number more precise. It
# is also invisible in the data alone; only the graph (or an experiment) reveals it. The paper's
# assumption "no confounder between $(S_t, A_t)$ and $S_{t+1}$" buys the right to read a model
# fitted to logged transitions as a causal model.
#
# ## When the model's $\hat z$ may stand in for $Z$
#
# Eqs. 3 and 4 put the estimate where the graph has $Z$. But $\hat z$ is not $Z$: it is computed
# from the history, and setting it moves no pendulum. What the method computes is the direct
# effect *in the model*, where $\hat f$ is the mechanism of the next state:
#
# $$
# \mathrm{CDE}^{\hat f}_{\hat z^i, \hat z^j}(s_t, a_t)
#   = \hat f(s_t, a_t, \hat z^i) - \hat f(s_t, a_t, \hat z^j).
# $$
#
# In the model this is eq. 3 with no assumption: the code sets $s_t$, $a_t$ and $\hat z$. It
# equals the world's direct effect between the two environments when three conditions hold:
#
# - (a) **$\hat z$ determines $Z$**: every history of one environment gives a context with the
#   same effect on $\hat f$, and different environments different ones. Then conditioning on
#   $\hat z$ is conditioning on $Z$, which blocks the back-door path $S_t \leftarrow Z \to S_{t+1}$.
#   No single loss asks for all of (a). The {term}`dist loss` asks for part of it: it
#   minimises the ACDE between contexts of the *same trajectory*, so that swapping one for the
#   other barely changes $\hat f$'s prediction. Contexts of *different* trajectories of one
#   environment are pulled together explicitly only by the relation loss, through the
#   intervention's soft targets (chapter 4).
# - (b) **no confounder between $(S_t, A_t)$ and $S_{t+1}$** (the section above);
# - (c) **positivity**: the data hold that environment's transitions near $(s, a)$, or $\hat f$
#   extrapolates correctly.
#
# :::{admonition} Why the conditions are needed, in more detail
# :class: dropdown
# A model fitted by maximum likelihood estimates $\mathbb{E}[S_{t+1} \mid s, a, \hat z]$, eq. 4
# with $\hat z$ in place of $Z$. That is the mechanism when (a)-(c) hold: there is then a map
# $z \mapsto \hat z(z)$ with $\hat f(s, a, \hat z(z)) = \mathbb{E}[S_{t+1} \mid do(S_t = s, A_t
# = a), do(Z = z)]$ at the states and actions the ACDE averages over. One more condition is
# built in: $\hat z$ enters only through $\hat f$'s direct input. The mediators are held at the
# data's $s_t$ and $a_t$, so in the model no path leads from $\hat z$ to $S_{t+1}$ through $S_t$
# or $A_t$. (In the agent one does: the planner chooses actions from $\hat z$. The ACDE never
# runs the planner.)
#
# If (a) fails, because $\hat z$ varies within an environment, then
# $\mathbb{E}[S_{t+1} \mid s, a, \hat z]$ averages the mechanism over the environments that
# $\hat z$ leaves possible. They are weighted by how likely each is *given* $s$: with $Z$ not
# pinned down, $S_t$ says something about it, and the back-door path is open again.
# :::
#
# The SCM shows both cases. We fit eq. 4 by regression on the same observational data, with a
# column $\hat z$ in place of $Z$:
#
# - $Z$ itself;
# - an ideal encoder that relabels the environments, $\hat z = 2Z + 1$ (queried at $3$ and $-1$);
# - a noisy encoder, $\hat z = Z + \varepsilon$ with $\varepsilon \sim \mathcal{N}(0, 0.5^2)$
#   drawn afresh for every transition.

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
# A context that relabels the environments serves as well as $Z$, and the regression recovers
# eq. 3. The noisy context does not. On the same transitions, the same regression reports a
# direct effect well short of eq. 3, although nothing about the system changed. So the ACDE of a
# learned model is a distance between environments only as far as its contexts already separate
# them.
#
# ## From one CDE to the ACDE (eq. 5)
#
# The direct effect depends on the state, so the paper averages its magnitude over states. To
# stay close to the training distribution, it takes $n_{\mathrm{acde}}$ states and actions of the
# current mini-batch (the notation page says why the book writes $n_{\mathrm{acde}}$ where the
# paper takes all $N$):
#
# $$
# \mathrm{ACDE}_{\hat z^i, \hat z^j}
#   = \frac{1}{n_{\mathrm{acde}}} \sum_{n=1}^{n_{\mathrm{acde}}}
#     \left| \mathrm{CDE}_{\hat z^i, \hat z^j}(s_t^n, a_t^n) \right|.
# \tag{5}
# $$
#
# With eq. 4, each CDE is a difference of two model predictions. So the ACDE between every pair
# of contexts needs only forward passes of $\hat f$. `acde` computes that matrix for any
# `mean_fn(obs, act, z)`. Here we hand it the *true* mechanism of the SCM (`scm.as_mean_fn()`)
# and a batch of observed states ({numref}`fig-acde-matrix`). The next chapter feeds it the
# learned model and the estimated $\hat z$.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The ACDE (eq. 5) between the SCM's four environments, from its true mechanism over a batch of 256 observed states. Each cell is the mean absolute direct effect of switching Z between its row's and its column's value.", "name": "fig-acde-matrix"}, "image": {"alt": "A four by four heat map labelled -1.0, -0.5, +0.5, +1.0 on both axes, with the value written in each cell. The diagonal is zero; values grow towards the corners, where Z differs most."}}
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
# The ACDE is zero on the diagonal, symmetric, and grows with $|z^i - z^j|$. It is a distance
# between environments that looks only at the direct path. In the method, the contexts are
# estimates from single trajectories. Two trajectories of one environment should then be at an
# ACDE close to 0, however different their states and actions were.
#
# ## Exercises
#
# **Exercise 1.** From the structural equation of $S_{t+1}$ (in the box "The SCM's
# equations"), compute by hand the direct effect of switching from $z^j = 0.5$ to $z^i = 1.0$ at
# $s_t = -1$, $a_t = 0$, for the unconfounded `scm`. Use the fields `scm.next_z` ($b_z$) and
# `scm.next_sz` ($b_{sz}$). Store it in `answer_1` (a float).

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # Only the Z terms of S_{t+1} change when S_t and A_t are held fixed.
    answer_1 = (scm.next_z + scm.next_sz * -1.0) * (1.0 - 0.5)

# %%
check_form("answer_1", answer_1, kind=float)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_1 = cde_closed_form(scm, -1.0, 0.0, 1.0, 0.5)
check("answer_1", answer_1, expected_1, hint="which terms of S_{t+1} contain Z?")

# %% [markdown]
# **Exercise 2.** The *total* effect lets the mediators move:
# $\mathbb{E}[S_{t+1} \mid do(Z = 1)] - \mathbb{E}[S_{t+1} \mid do(Z = -1)]$. Estimate it for
# `scm` by sampling, with `scm.sample(100_000, rng, do={"Z": ...})`. Store it in `answer_2` (a
# float). Compare it with the direct effect at $s_t = 0$, which is $2 b_z$ (`2 * scm.next_z`).

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    world_i = scm.sample(100_000, rng, do={"Z": 1.0})["S_next"]
    world_j = scm.sample(100_000, rng, do={"Z": -1.0})["S_next"]
    answer_2 = world_i.mean() - world_j.mean()

# %%
check_form("answer_2", answer_2, kind=float)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_2 = total_effect_closed_form(scm, 1.0, -1.0)
hint_2 = 'the mean of S_next under do={"Z": 1.0} minus its mean under do={"Z": -1.0}'
check("answer_2", answer_2, expected_2, tol=0.05, hint=hint_2)

# %% [markdown]
# **Question 1 (interpretation).** Is the total effect of Exercise 2 larger or smaller than the
# direct effect at $s_t = 0$? Which path of {numref}`fig-causal-graph` makes the difference, and
# why would that path blur a comparison of environments? Answer in two or three sentences in the
# cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# The total effect is larger than the direct effect $2 b_z$. The extra comes from the mediated
# path $Z \to S_t \to S_{t+1}$, which adds $b_s c_{sz}$ per unit of $Z$. The two routes into
# $A_t$ cancel in this SCM ($\pi_s c_{sz} + \pi_z = 0$). A mediated path depends on which states
# a trajectory visits and what the policy does, which vary within one environment. So the
# total effect would call two trajectories of one environment different.
#
# *Grading guide:* full credit says "larger", names $Z \to S_t \to S_{t+1}$ (through the state),
# and says that mediated effects vary with the state and policy, not only with the environment.
# :::

# %% tags=["remove-cell"]
# The model answer: larger than 2 b_z; the state path adds b_s c_sz per unit of Z; the action
# routes cancel.
_total = total_effect_closed_form(scm, 1.0, -1.0)
assert _total > 2 * scm.next_z + 0.1, _total
assert abs(scm.policy_s * scm.state_z + scm.policy_z) < 1e-12
assert abs(_total - 2 * (scm.next_z + scm.next_s * scm.state_z)) < 1e-9, _total

# %% [markdown]
# **Exercise 3.** The confounded bias needs the path $Z \to S_t \leftarrow U \to S_{t+1}$. Build a
# confounded SCM in which $Z$ does not act on $S_t$ (`dataclasses.replace(scm_u, state_z=0.0)`).
# Estimate eq. 4 at $(s_0, a_0, z^i, z^j)$ with `cde_by_conditioning` and `N_OBS` samples.
# Store it in `answer_3` (a float). It should match the interventional value, although $U$ is
# still there.

# %%
answer_3 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    no_collider = dataclasses.replace(scm_u, state_z=0.0)
    answer_3 = cde_by_conditioning(no_collider, s0, a0, zi, zj, N_OBS, rng)

# %%
check_form("answer_3", answer_3, kind=float)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_3 = cde_closed_form(dataclasses.replace(scm_u, state_z=0.0), s0, a0, zi, zj)
hint_3 = "cde_by_conditioning on the SCM with state_z=0.0, at (s0, a0, zi, zj), N_OBS samples"
check("answer_3", answer_3, expected_3, tol=0.05, hint=hint_3)

# %% [markdown]
# **Question 2 (interpretation).** Early in training, the encoder's contexts of one environment
# are still spread out, like the noisy encoder above. What does that mean for the ACDE the
# method computes between two contexts at that time? Answer in two or three sentences in the
# cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# With spread-out contexts, condition (a) fails: a context does not pin down the environment. The
# model's direct effect is then not the environments' direct effect; for the noisy encoder, the
# regression's CDE fell well short of eq. 3. So early ACDEs understate the difference between
# environments, and the similarity weights built on them are unreliable until the contexts
# separate.
#
# *Grading guide:* full credit links spread contexts to condition (a) (or the open back-door
# path through $S_t$) and says the ACDE is then not a faithful distance between environments.
# :::

# %% [markdown]
# ## Summary
#
# - The hidden factor $Z$ reaches $S_{t+1}$ directly and through the mediators $S_t$ and $A_t$.
#   The **controlled direct effect** (eq. 3) fixes the mediators, switches $Z$ and compares the
#   next states.
# - With no confounder of $(S_t, A_t)$ and $S_{t+1}$, eq. 3 equals eq. 4, which a learned model
#   computes. A hidden confounder biases eq. 4, with no warning from the data.
# - The model's $\hat z$ may stand in for $Z$ only as far as it determines the environment.
# - Averaging $|\mathrm{CDE}|$ over a batch's states gives the ACDE (eq. 5), a distance between
#   contexts. The next chapter turns it into similarity weights.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sections 3.1 and 3.4, Figure 3.
# - {cite:t}`pearl2001direct`: the controlled direct effect.
# - {cite:t}`pearl2000causality`: the do-calculus; rule 2.
# - {cite:t}`pearl2016causal`: back-door paths, colliders.
