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
# # Planning: CEM, MPC and zero-shot returns
#
# A dynamics model earns returns only through a planner. This chapter builds the planner the
# paper uses: the cross-entropy method (CEM) inside model-predictive control (MPC). It runs it
# first with the *true* pendulum physics, a reference that removes model error, and then with
# the models of chapter 5 on the unseen test settings, beside the paper's table.

# %% tags=["hide-input"]
# %matplotlib inline
import dataclasses
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from ria_core import (
    TEST_RETURNS,
    CEMConfig,
    CEMOptimizer,
    Config,
    CountingModel,
    RandomPolicy,
    RecordingObjective,
    TruePendulumModel,
    TwoBumps,
    action_bounds,
    cached_run,
    chapter_card,
    check,
    check_form,
    collect,
    current_scale,
    get_family,
    make_agent,
    method_colors,
    model_agent,
    pick_settings,
    solutions_enabled,
    summarise_returns,
)

SCALE = current_scale()
cfg = Config.for_scale()
spec = get_family(cfg.env)
low, high = action_bounds(cfg.env)
EVAL_SEED = cfg.seed + 10_000  # the seed `cached_run` evaluates returns with: same episodes
# Planning with a learned ensemble is the slow part of an episode on a laptop CPU, so the
# close-up episodes at the end are cut short (the returns table uses full 200-step episodes).
CLOSE_UP_STEPS = 20 if SCALE == "smoke" else 100
print("scale:", SCALE, "| env:", cfg.env, "| planner:", cfg.planner)

# %% tags=["remove-input"]
chapter_card("06_planning")

# %% [markdown]
# **Core:** the cross-entropy method, model-predictive control and the zero-shot returns
# (about 20 minutes). "When the exact model is not enough" and "One episode up close" can wait
# for a second reading. How this book's returns protocol was fixed (planner budget, pilot,
# costs) is in the research record, {doc}`r9_planning_protocol`.
#
# **You need** the pendulum family (chapter 1) and the trained models of chapter 5
# (`cached_run` reloads them, or trains them if this chapter runs first). The symbols are
# those of the notation page: $H$ the planning horizon, $n_{\mathrm{cand}}$ and
# $n_{\mathrm{elite}}$ CEM's candidates and elites, $E$ the ensemble size.

# %% [markdown]
# ## The cross-entropy method
#
# {term}`CEM` {cite:p}`deboer2005tutorial` maximises a black-box function $J(x)$ over a box
# $[l, u]$ without gradients. It keeps a Gaussian $\mathcal{N}(\mu, \sigma^2)$, one mean and
# variance per coordinate, and repeats:
#
# 1. draw $n_{\mathrm{cand}}$ candidates $x_1, \dots, x_{n_{\mathrm{cand}}}$ from the Gaussian
#    (PETS' variant, {cite:p}`chua2018deep`, truncates it at $\pm 2\sigma$ and shrinks
#    $\sigma$ near the bounds, so every candidate is feasible);
# 2. score them, $J(x_c)$, and keep the $n_{\mathrm{elite}}$ best, the *elites*;
# 3. refit the Gaussian to the elites, smoothed with the old one:
#    $\mu \gets \alpha\,\mu + (1 - \alpha)\,\mathrm{mean}(\text{elites})$,
#    $\sigma^2 \gets \alpha\,\sigma^2 + (1 - \alpha)\,\mathrm{var}(\text{elites})$.
#
# After the last iteration the mean $\mu$ is the answer. `CEMOptimizer` knows nothing about
# reinforcement learning: it solves `n` independent problems of any shape at once. Its default
# `CEMConfig` is the paper's: 200 candidates, 50 elites, 5 iterations, $\alpha = 0.1$. We let
# it find the higher of two bumps in the square $[-2, 2]^2$ (`TwoBumps`), recording every
# population it draws (`RecordingObjective`).

# %%
toy_objective = TwoBumps()
PEAKS = toy_objective.peaks
toy_cfg = CEMConfig()
cem = CEMOptimizer(
    toy_cfg, torch.full((2,), -2.0), torch.full((2,), 2.0), torch.Generator().manual_seed(1)
)
recorded = RecordingObjective(toy_objective)
solution = cem.optimize(recorded, cem.middle[None])[0]
populations = recorded.populations
print("CEM config:", toy_cfg)
print("solution:", solution.numpy().round(3), "| objective:", float(toy_objective(solution)))

# %% tags=["hide-input"] mystnb={"figure": {"caption": "CEM on two bumps. Each panel is one iteration: its candidates (blue) and elites (orange) over the objective (grey, darker is higher). The population shrinks onto the higher bump, top right.", "name": "fig-cem-bumps"}, "image": {"alt": "Five square panels, one per CEM iteration, over a grey contour map with two bumps. In the first panel blue candidates cover much of the square and orange elites sit on both bumps; in later panels the points shrink onto the upper-right, higher bump."}}
grid = torch.linspace(-2, 2, 121)
gx, gy = torch.meshgrid(grid, grid, indexing="xy")
surface = toy_objective(torch.stack([gx, gy], -1))
fig, axes = plt.subplots(1, len(populations), figsize=(3.0 * len(populations), 3.2))
for i, (ax, pop) in enumerate(zip(axes, populations, strict=True)):
    elites = pop[toy_objective(pop).topk(toy_cfg.elites).indices]
    ax.contourf(gx, gy, surface, levels=12, cmap="Greys")
    ax.scatter(pop[:, 0], pop[:, 1], s=5, c="tab:blue", label="candidates")
    ax.scatter(elites[:, 0], elites[:, 1], s=7, c="tab:orange", label="elites")
    ax.set(title=f"iteration {i + 1}", xlim=(-2, 2), ylim=(-2, 2), xticks=[], yticks=[])
    ax.set_aspect("equal")
axes[0].legend(loc="lower right", fontsize=7)
fig.tight_layout()
plt.show()

# %%
spread = [pop.std(dim=0).mean().item() for pop in populations]
print("population std per iteration:", np.round(spread, 3))
last_elites = populations[-1][toy_objective(populations[-1]).topk(toy_cfg.elites).indices]
print(
    "distance of the last elites' mean from the higher bump:",
    round(float((last_elites.mean(0) - PEAKS[0]).norm()), 3),
)
first_elites = populations[0][toy_objective(populations[0]).topk(toy_cfg.elites).indices]
nearer_higher = (first_elites - PEAKS[0]).norm(dim=1) < (first_elites - PEAKS[1]).norm(dim=1)
print(f"share of the first elites nearer the higher bump: {nearer_higher.float().mean():.2f}")

# %% tags=["remove-cell"]
assert all(b < a for a, b in zip(spread, spread[1:], strict=False)), spread  # concentrates
assert spread[0] > 0.4, spread  # the first population covers much of the square
assert float((last_elites.mean(0) - PEAKS[0]).norm()) < 0.3  # on the higher bump
assert float((solution - PEAKS[0]).norm()) < 0.3, solution
assert 0.5 < float(nearer_higher.float().mean()) < 0.7  # "split ..., slightly more on the higher"
assert toy_cfg == Config.for_scale("paper").planner.cem  # the default is the paper's

# %% [markdown]
# The first population covers much of the square. Its elites split between the two bumps,
# slightly more of them on the higher one (the share printed above). Each refit centres the
# next population on the elites' mean and shrinks it: the standard deviations fall from one
# iteration to the next. The side with more elites pulls the mean its way, and the elites on
# the lower bump are left behind. So CEM is a *local* search: had more of the first elites
# landed on the lower bump, it would have settled there.
#
# **Exercise 1.** Do CEM's first refit by hand. From the first population `populations[0]`,
# keep the `toy_cfg.elites` candidates with the highest `toy_objective`, and compute the new
# mean $\mu_1 = \alpha\,\mu_0 + (1 - \alpha)\,\mathrm{mean}(\text{elites})$, with
# $\mu_0$ = `cem.middle` (the centre of the square) and $\alpha$ = `toy_cfg.alpha`. Store it
# in `answer_1`, a tensor of shape `(2,)`.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    _pop = populations[0]
    _elites = _pop[toy_objective(_pop).topk(toy_cfg.elites).indices]
    answer_1 = toy_cfg.alpha * cem.middle + (1 - toy_cfg.alpha) * _elites.mean(0)

# %%
check_form("answer_1", answer_1, shape=(2,), low=-2.0, high=2.0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
# CEM with one iteration, from the same generator seed, draws the same first population and
# returns its first refit's mean: the library's own answer.
_one = CEMOptimizer(
    dataclasses.replace(toy_cfg, iterations=1),
    torch.full((2,), -2.0),
    torch.full((2,), 2.0),
    torch.Generator().manual_seed(1),
)
expected_1 = _one.optimize(toy_objective, _one.middle[None])[0]
check(
    "answer_1",
    answer_1,
    expected_1,
    tol=1e-5,
    hint="elites: topk of the objective; then alpha * old mean + (1 - alpha) * elites' mean",
)

# %% [markdown]
# In MPC the candidates are whole action sequences, and $J$ is their predicted return.
#
# ## Model-predictive control
#
# At every real step $t$ the agent {cite:p}`maciejowski2002predictive`:
#
# 1. encodes the context once from the last $k$ real transitions,
#    $\hat z_t = g(\tau_{t-k:t-1})$, and holds it fixed over the plan;
# 2. optimises an action sequence $a_{t:t+H-1}$ with CEM, scoring each candidate by its
#    predicted return under the model and the *known* reward function,
#
# $$
# \begin{aligned}
# J(a_{t:t+H-1}) &= \frac{1}{P} \sum_{p=1}^{P} \sum_{u=t}^{t+H-1}
#   r\big(\hat s^p_u, a_u, \hat s^p_{u+1}\big), \\
# \hat s^p_{u+1} &= \hat f_{e(p)}\big(\hat s^p_u, a_u, \hat z_t\big), \quad
# \hat s^p_t = s_t ;
# \end{aligned}
# $$
#
# 3. executes only the first action $a_t$, observes $s_{t+1}$, and starts again, warm-started
#    with the rest of the plan shifted by one step.
#
# The $P$ particles follow PETS' *TS-$\infty$* propagation: each is bound to one ensemble
# member $e(p)$ for the whole horizon. So a candidate scores well only if it is good under
# every member's view of the dynamics. The paper (after CaDM {cite:p}`lee2020context` and TMCL
# {cite:p}`seo2020trajectory`) uses $H = 30$, $n_{\mathrm{cand}} = 200$ and $P = 20$
# particles (`Config.for_scale("paper")`); this build uses `cfg.planner` (printed at the top).
# With `sample=False` (the default, as in the reference code) the particles of one member
# coincide, so the planner computes one per member.
#
# `MPCAgent` plans for many environments at once and sees no model, only a *score function*
# that gives every candidate's predicted return. `model_agent(model, reward_fn, low, high,
# cfg.planner, seed)` builds both from any object with `ensemble_size`,
# `planning_context(history)` (what it holds fixed over the horizon: $\hat z$ for a contextual
# model) and `predict_next_obs(obs, act, z)`. `CountingModel` wraps such a model and counts
# its calls, which shows the shape of one planning step.

# %%
counter = CountingModel(TruePendulumModel(mass=1.0, length=1.0))
agent = model_agent(counter, spec.reward_fn, low, high, cfg.planner, seed=0)
n_envs = 3
obs = np.tile(np.array([[-1.0, 0.0, 0.0]], np.float32), (n_envs, 1))  # hanging down, at rest
history = np.zeros((n_envs, cfg.model.history_len, 2 * spec.obs_dim + spec.act_dim), np.float32)
agent.reset(n_envs)
action = agent.act(obs, history)
print("actions:", action.ravel().round(3))
print("planning_context calls:", counter.context_calls)
print("predict_next_obs calls:", len(counter.predict_rows), "each on rows", counter.predict_rows[0])

# %% tags=["remove-cell"]
_plan = cfg.planner
assert counter.context_calls == 1
assert len(counter.predict_rows) == _plan.horizon * _plan.cem.iterations
_rows = counter.ensemble_size * n_envs * _plan.cem.population
assert {int(np.prod(r)) for r in counter.predict_rows} == {_rows}, counter.predict_rows[0]
assert counter.ensemble_size == 1
assert tuple(counter.predict_rows[0]) == (1, n_envs * _plan.cem.population)
_paper = Config.for_scale("paper")
assert (_paper.planner.horizon, _paper.planner.cem.population) == (30, 200)
assert (_paper.planner.cem.iterations, _paper.planner.particles) == (5, 20)
assert (_paper.model.ensemble_size, _paper.model.n_hidden, _paper.model.hidden_dim) == (5, 4, 200)


# %% [markdown]
# One real step makes one `planning_context` call and $H \times$ (CEM iterations) model
# steps. Each step is on $E \times n \times n_{\mathrm{cand}}$ rows (members, environments,
# candidates): every candidate of every environment is rolled out in one batch. The true
# physics counted here has one "member" ($E = 1$, printed rows $[E, n \cdot
# n_{\mathrm{cand}}]$); a learned ensemble has one block of rows per member. At the paper's
# scale that is 150,000 evaluations of a 4 × 200 network per real step; the research record
# ({doc}`r9_planning_protocol`) measures what that costs.
#
# ## A reference: planning with the true physics
#
# `TruePendulumModel` is gymnasium's pendulum written in torch. Given one $(m, l)$ per
# environment, its `planning_context` returns the true parameters, so the planner gets a
# perfect model of every test setting. This removes every *model* error and leaves only the
# *planner's*: a short horizon, few candidates, a stochastic search. It is the natural
# reference for the learned models, though not always a ceiling (see below). We run it on
# exactly the test episodes that `cached_run` evaluated the learned models on: same settings,
# same seed, hence the same start states.

# %%
test_settings = spec.settings("test")
env_ids = [i for i in pick_settings(cfg, "test") for _ in range(cfg.eval_episodes_per_setting)]
oracle = TruePendulumModel(
    mass=[test_settings[i]["mass"] for i in env_ids],
    length=[test_settings[i]["length"] for i in env_ids],
)
oracle_agent = model_agent(oracle, spec.reward_fn, low, high, cfg.planner, seed=EVAL_SEED)
oracle_trajs = collect(cfg.env, "test", len(env_ids), oracle_agent, seed=EVAL_SEED, env_ids=env_ids)
oracle_returns = summarise_returns(oracle_trajs, spec.test_groups)
print(
    f"true physics: {oracle_returns['mean']:.1f} +- {oracle_returns['std']:.1f} over "
    f"{oracle_returns['episodes']} test episodes"
)


# %% [markdown]
# ## Zero-shot returns of the learned models
#
# Now the learned models plan in the same test settings, which none of them saw in training.
# There is no adaptation step: $\hat z$ comes from the real history of the current episode
# only. `cached_run(..., evaluate=True)` has already run this evaluation (`evaluate_returns`)
# and stored the returns per setting, per test group and overall. Groups 0 and 1 are the
# light, long pendulums, groups 2 and 3 the heavy, short ones (chapter 1).

# %% tags=["remove-cell"]
for _g, _ids in enumerate(spec.test_groups):
    _light = [test_settings[i]["mass"] < 1 < test_settings[i]["length"] for i in _ids]
    _heavy = [test_settings[i]["length"] < 1 < test_settings[i]["mass"] for i in _ids]
    assert all(_light) if _g < 2 else all(_heavy), (_g, _ids)


# %%
METHODS = ("ria", "no_intervention", "true_label")
runs = {m: cached_run(Config.for_scale(method=m), evaluate=True, progress=False) for m in METHODS}
returns = {"true physics": oracle_returns}
returns.update({m: runs[m][1]["test_return"] for m in METHODS})
zero_policy = RandomPolicy(np.zeros_like(low), np.zeros_like(high), seed=0)  # always u = 0
returns["zero torque"] = summarise_returns(
    collect(cfg.env, "test", len(env_ids), zero_policy, seed=EVAL_SEED, env_ids=env_ids),
    spec.test_groups,
)
paper_names = {"ria": "RIA"}
mean_std = "{:.1f} ± {:.1f}".format  # a return's mean ± std, as the table prints it
rows = {}
for name, summary in returns.items():
    row = {f"group {g['group']}": mean_std(g["mean"], g["std"]) for g in summary["per_group"]}
    row["all test (ours)"] = mean_std(summary["mean"], summary["std"])
    paper = TEST_RETURNS["pendulum"].get(paper_names.get(name, ""))
    row["paper"] = "" if paper is None else f"{paper:g}"
    rows[name] = row
for name in ("PETS", "CaDM", "TMCL"):
    rows[f"{name} (paper only)"] = {"paper": f"{TEST_RETURNS['pendulum'][name]:g}"}
return_table = pd.DataFrame.from_dict(rows, orient="index").fillna("")
episodes_per_group = {
    g: sum(i in members for i in env_ids) for g, members in enumerate(spec.test_groups)
}
print(
    "test episodes behind each group's mean ± std: "
    + ", ".join(f"group {g}: {n}" for g, n in episodes_per_group.items())
)
return_table

# %% tags=["remove-cell"]
# Zero torque is far below every return of the paper's table, and each group's numbers come
# from very few episodes.
assert max(TEST_RETURNS["pendulum"].values()) < 0
assert min(TEST_RETURNS["pendulum"].values()) > returns["zero torque"]["mean"] + 500
_per_group = [sum(i in members for i in env_ids) for members in spec.test_groups]
assert max(_per_group) <= 4, _per_group
if SCALE == "book":  # "two at book scale: two settings per group, one episode each"
    assert _per_group == [2, 2, 2, 2] and cfg.eval_episodes_per_setting == 1, _per_group
assert Config.for_scale("paper").eval_episodes_per_setting == 10
# The ± of two episodes is half the distance between them (a population std).
for _g in oracle_returns["per_group"]:
    _r = [t.episode_return for t in oracle_trajs if t.env_id in spec.test_groups[_g["group"]]]
    if len(_r) == 2:
        assert abs(_g["std"] - abs(_r[0] - _r[1]) / 2) < 1e-6 * max(1.0, abs(_r[0])), (_g, _r)
_paper_order = [TEST_RETURNS["pendulum"][m] for m in ("RIA", "TMCL", "CaDM", "PETS")]
assert _paper_order == sorted(_paper_order, reverse=True), _paper_order


# %% tags=["hide-input"] mystnb={"figure": {"caption": "Zero-shot returns per test group (mean and standard deviation over the group's episodes) for the true-physics planner, the three learned models of chapter 5 and zero torque. The dashed line is the paper's RIA return over all test settings.", "name": "fig-zero-shot-returns"}, "image": {"alt": "Grouped bar chart, one group of bars per test group 0 to 3, one bar per planner: true physics, ria, no_intervention, true_label and zero torque, with error bars. Returns are negative; higher is better. A dashed horizontal line marks the paper's RIA return."}}
fig, ax = plt.subplots(figsize=(9, 3.8))
names = list(returns)
colours = method_colors(names)  # the same colour for a method in every figure of the book
groups = [g["group"] for g in oracle_returns["per_group"]]
width = 0.8 / len(names)
for i, name in enumerate(names):
    per_group = {g["group"]: g for g in returns[name]["per_group"]}
    ax.bar(
        np.array(groups) + (i - (len(names) - 1) / 2) * width,
        [per_group[g]["mean"] if g in per_group else np.nan for g in groups],
        width,
        yerr=[per_group[g]["std"] if g in per_group else np.nan for g in groups],
        label=name,
        color=colours[name],
    )
ax.axhline(TEST_RETURNS["pendulum"]["RIA"], color="k", ls="--", lw=1, label="paper: RIA, all")
ax.set_xticks(groups, [f"group {g}" for g in groups])
ax.set(ylabel="return (higher is better)", title="zero-shot returns on the unseen settings")
ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1))
fig.tight_layout()
plt.show()


# %%
gap = {m: returns[m]["mean"] - oracle_returns["mean"] for m in METHODS}
for m in METHODS:
    print(f"{m:16s} mean test return {returns[m]['mean']:8.1f}  (vs true physics {gap[m]:+.1f})")
print(f"best learned model here: {max(METHODS, key=lambda m: returns[m]['mean'])}")
print(f"paper, pendulum test returns: {TEST_RETURNS['pendulum']}")


# %% [markdown]
# How to read the table. "Zero torque" (the pendulum just hangs) is the floor: a planner that
# cannot beat it has gained nothing from its model. Every return of the paper's table lies
# well above it. Each group's mean and standard deviation come from the few episodes printed
# above the table: two at book scale (two settings per group, one episode each). The $\pm$ of
# two episodes is half the distance between their returns, not a spread to rely on.
#
# Compare with the paper with care. Its returns come from models trained for 20 iterations of
# MPC-collected data, 50 epochs each, planned with $H = 30$ and 200 candidates, and averaged
# over ten runs for RIA (three for the baselines). The paper does not say how many episodes
# per test setting its returns average; the authors' released code evaluates ten per test
# setting (the `paper` preset's `eval_episodes_per_setting`). This build trains far less
# (chapter 5), plans with a lighter planner, and reports one seed. So differences between our
# methods here are not evidence either way. Chapter 8 tests the paper's ordering (RIA above
# TMCL above CaDM above PETS) with stored runs at several seeds.
#
# ### When the exact model is not enough
#
# An exact model with a poor return can only mean a planning failure. Per test setting, we
# set the true-physics return beside two numbers from chapter 1: the largest angular
# acceleration the motor can give, $b\,u_{max}$ with $b = 3/(m l^2)$, and the gravity term
# $3g/(2l)$ it must beat to lift the pendulum straight up from the bottom. Where it cannot,
# the pendulum must be *pumped*: swung back and forth to gain energy. That takes longer than
# the planner looks ahead ($H$ = `cfg.planner.horizon` steps of 0.05 s).

# %%
ria_per_setting = {int(k): v for k, v in returns["ria"]["per_setting"].items()}
print(f"horizon: {cfg.planner.horizon} steps = {cfg.planner.horizon * 0.05:.2f} s")
lifts = {}
for i, oracle_return in sorted(oracle_returns["per_setting"].items()):
    m, l = test_settings[i]["mass"], test_settings[i]["length"]
    motor, gravity = 3 / (m * l**2) * float(high[0]), 3 * 10.0 / (2 * l)
    lifts[i] = motor > gravity
    print(
        f"setting {i:2d} (m = {m}, l = {l}): motor {motor:5.1f} vs gravity {gravity:4.1f}"
        f" rad/s^2, lifts directly: {str(motor > gravity):5s} | return: true physics"
        f" {oracle_return:7.1f}, ria {ria_per_setting.get(i, np.nan):7.1f}"
    )
worst = min(oracle_returns["per_setting"], key=oracle_returns["per_setting"].get)
print(f"worst true-physics setting: {worst}, lifts directly: {lifts[worst]}")
ria_wins = [
    i for i, r in oracle_returns["per_setting"].items() if ria_per_setting.get(i, -np.inf) > r
]
print("settings where ria beats the true-physics planner:", ria_wins or "none")


# %% [markdown]
# Wherever the true-physics return is far below the best ones, the planner, not the model,
# has failed. The last lines say whether the worst of them is a pendulum that must be pumped,
# and on which settings, if any, the RIA agent beat the exact-model planner. That can happen:
# a learned model's errors change which plans look good, and a wrong model can stumble on a
# swing that a myopic exact planner never tries. So "true physics" bounds the cost of *model*
# error on average, not the return of every episode.
#
# **Question 1 (interpretation).** Suppose you give the true-physics planner a horizon twice
# as long. Which test settings would you expect to gain, which could lose, and why? Use the
# lines printed above (motor against gravity) in your answer.
# Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# The pendulums whose motor cannot beat gravity must be pumped; a swing-up takes longer than a
# short horizon sees, so a longer horizon should help them most. Pendulums that lift directly
# gain little, and a longer horizon can even lose: CEM searches a longer action sequence with
# the same number of candidates, so its search is coarser. The research record measures this
# at the paper's budgets ({doc}`r9_planning_protocol`, the per-setting table): against the
# paper planner ($H = 30$), the budget with $H = 40$ earns more on each light, long pendulum
# and less on the two shortest ones (length 0.2).
#
# *Grading:* full credit names the pumped (motor < gravity) settings as the ones that gain, and
# gives a reason a longer horizon can cost (a larger search space for the same candidates).
# :::

# %% [markdown]
# :::{admonition} How this book's returns protocol was fixed (research record)
# :class: dropdown
# The returns that chapter 8 compares come from the `returns` preset. Its planner is
# $H = 30$ with 50 candidates and 3 CEM iterations: the cheapest budget within 3% of the paper
# planner's return on the *training* settings, where MPC collects its data. A rule fixed
# before the runs asked for a budget within 3% on both training and test settings; only the
# paper planner itself ($H = 30$, 200 candidates, 5 iterations) met it. On the test settings
# the `returns` planner loses about a tenth of the paper planner's return, a loss the preset
# accepts for a fifth of the cost. The preset runs 5 iterations of Algorithm 1, fewer than a
# pilot's learning curve asked for. {doc}`r9_planning_protocol` gives the measurements, the
# rule, the pilot and the costs behind each choice.
# :::

# %% tags=["remove-cell"]
# The box above, against the stored planner-budget bench (read in full in the research record).
_budget = json.loads((Path("..") / "bench" / "results" / "planner_budget.json").read_text())
_rows = {b["name"]: b for b in _budget["budgets"]}
_cheap = _budget["cheapest_within_tolerance"]
_rp = Config.for_scale("returns").planner
assert _cheap["train"] == "H30 P50 I3" and _budget["chosen"]["name"] == "H30 P200 I5"
assert (_rp.horizon, _rp.cem.population, _rp.cem.iterations) == (30, 50, 3)
assert _budget["tolerance"] == 0.03
assert -0.15 < _rows["H30 P50 I3"]["change_vs_paper"]["test"] < -0.08  # "about a tenth"
assert 0.15 < _rows["H30 P50 I3"]["model_cost_vs_paper"] < 0.25  # "a fifth of the cost"
assert Config.for_scale("returns").iterations == 5

# %% [markdown]
# ## One episode up close: a light and a heavy pendulum
#
# We pick the lightest and the heaviest test pendulums and watch the RIA agent in each, beside
# the true-physics planner from the same start, for the first `CLOSE_UP_STEPS` steps of an
# episode (`collect(..., max_steps=...)`; a full episode is 200 steps of 0.05 s). The angle is
# read back from the observation, $\theta = \operatorname{atan2}(\sin\theta, \cos\theta)$,
# with $\theta = 0$ upright and $\pm\pi$ hanging down; we draw $|\theta|$, the distance from
# upright, which does not jump when the pendulum passes through the bottom. Mass alone does not
# say how hard a pendulum is to swing: the heaviest test pendulum is also one of the shortest,
# so its torque gain $b = 3/(m l^2)$ (chapter 1; in the panel titles) is several times the
# lightest one's and above every training setting's.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "One episode up close: the RIA agent and the true-physics planner on the lightest (left) and the heaviest (right) test pendulum, from the same start. Top: distance from upright; bottom: torque.", "name": "fig-close-up"}, "image": {"alt": "Two columns of two line plots. Top row: the absolute angle from upright over time for the RIA agent and the true-physics planner, one column per test pendulum; bottom row: the torque each applied. The legends give each episode's return."}}
light = min(range(len(test_settings)), key=lambda i: test_settings[i]["mass"])
heavy = max(range(len(test_settings)), key=lambda i: test_settings[i]["mass"])
pair = [light, heavy]
gain = {i: 3 / (test_settings[i]["mass"] * test_settings[i]["length"] ** 2) for i in pair}
ria_model = runs["ria"][0].model
episodes = {
    "ria": collect(
        cfg.env,
        "test",
        2,
        make_agent(ria_model, cfg, seed=0),
        seed=1,
        env_ids=pair,
        max_steps=CLOSE_UP_STEPS,
    ),
    "true physics": collect(
        cfg.env,
        "test",
        2,
        model_agent(
            TruePendulumModel(
                mass=[test_settings[i]["mass"] for i in pair],
                length=[test_settings[i]["length"] for i in pair],
            ),
            spec.reward_fn,
            low,
            high,
            cfg.planner,
            seed=0,
        ),
        seed=1,
        env_ids=pair,
        max_steps=CLOSE_UP_STEPS,
    ),
}

fig, axes = plt.subplots(2, 2, figsize=(11, 5.5), sharex=True)
seconds = np.arange(CLOSE_UP_STEPS) * 0.05
close_up_colours = {**method_colors(["ria"]), "true physics": colours["true physics"]}
for col, setting in enumerate(pair):
    for name, trajs in episodes.items():
        traj = trajs[col]
        theta = np.arctan2(traj.obs[:, 1], traj.obs[:, 0])
        label = f"{name} (return {traj.episode_return:.0f} in {seconds[-1] + 0.05:.0f} s)"
        axes[0, col].plot(seconds, np.abs(theta), label=label, color=close_up_colours[name])
        axes[1, col].plot(seconds, traj.act[:, 0], lw=0.8, color=close_up_colours[name])
    params = test_settings[setting]
    axes[0, col].set(
        title=(
            f"test setting {setting}: m = {params['mass']}, l = {params['length']}, "
            f"b = {gain[setting]:.1f}"
        ),
        ylabel="|θ| (rad): 0 upright, π down",
        ylim=(-0.1, 3.3),
    )
    axes[1, col].set(xlabel="time (s)", ylabel="torque u")
    axes[0, col].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# "The heaviest test pendulum is also one of the shortest; its gain is several times the
# lightest one's and above every training setting's."
_train = spec.settings("train")
_lengths = sorted({s["length"] for s in test_settings})
assert test_settings[heavy]["length"] <= _lengths[1], test_settings[heavy]
assert gain[heavy] > 3 * gain[light], gain
assert gain[heavy] > max(3 / (s["mass"] * s["length"] ** 2) for s in _train), gain

# %%
last_second = int(round(1 / 0.05))
for col, setting in enumerate(pair):
    for name, trajs in episodes.items():
        theta = np.arctan2(trajs[col].obs[-last_second:, 1], trajs[col].obs[-last_second:, 0])
        upright = bool(np.abs(theta).max() < 0.5)
        print(f"setting {setting:2d}, {name:12s}: upright over the last second: {upright}")


# %% [markdown]
# The two episodes show the failure modes that the returns average over. The lines under the
# figure say whether each agent holds its pendulum upright ($|\theta| < 0.5$) over the last
# second of the window. Where the RIA agent's curve departs from the exact-model planner's
# (overshooting, falling back, swinging through the top), it pays for the learned model's
# error on this unseen setting: chapter 5's open-loop curves. The returns in the legends are
# for these `CLOSE_UP_STEPS` steps only.
#
# **Exercise 2.** How good is the exact-model planner? The reward is
# $-(\theta^2 + 0.1\,\dot\theta^2 + 0.001\,u^2)$ per step, so a pendulum that hangs still for a
# whole episode earns about $-\pi^2$ per step. Using `returns["zero torque"]` and
# `returns["true physics"]`, compute the fraction of the way from "hang still" to a perfect
# score of 0 that the true-physics planner covers on the test settings,
# $1 - R_\text{true} / R_\text{zero}$ (the means over all test episodes). Store it in
# `answer_2`, a float.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    answer_2 = 1 - returns["true physics"]["mean"] / returns["zero torque"]["mean"]

# %%
check_form("answer_2", answer_2, kind=float, high=1.0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_2 = 1 - oracle_returns["mean"] / returns["zero torque"]["mean"]
check(
    "answer_2", answer_2, expected_2, hint='the "mean" of the two returns, in 1 - R_true / R_zero'
)

# %% [markdown]
# ## Summary
#
# - CEM maximises a black-box objective by sampling a Gaussian, keeping the elites and
#   refitting; `CEMOptimizer` solves many problems at once and defaults to the paper's
#   settings.
# - The MPC agent infers $\hat z$ once per real step from the real history. It scores candidate
#   action sequences by their predicted return under the model and the known reward, with
#   TS-$\infty$ particles bound to ensemble members, and executes the first action.
# - Planning with the true physics (`TruePendulumModel`) removes model error and leaves the
#   planner's own. On a pendulum that must be pumped, a short horizon can fail even with the
#   exact model (the lines printed with the table say where it did at this scale). Zero torque
#   is the floor.
# - `cached_run(..., evaluate=True)` reports the learned models' zero-shot returns per test
#   group and overall. At book scale they are one seed of small runs, so their ordering is not
#   evidence; chapter 8 compares stored runs at several seeds.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sec. 4 (planning, Table 1).
# - {cite:t}`chua2018deep` (PETS): CEM with truncated sampling, TS-$\infty$ particles.
# - {cite:t}`deboer2005tutorial`: the cross-entropy method.
# - {cite:t}`lee2020context` (CaDM): the pendulum protocol and the PETS numbers the paper
#   copies.
# - {cite:t}`maciejowski2002predictive`: MPC.
