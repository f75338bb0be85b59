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
# **You will learn**
#
# - the cross-entropy method (CEM), a derivative-free optimiser, on a 2-D toy problem;
# - model-predictive control (MPC): how the agent plans with a learned model and the known
#   reward, with the context $\hat z$ inferred once per real step from the real history, and
#   how TS-$\infty$ particles carry the ensemble's uncertainty;
# - what the planner achieves with the *true* pendulum physics: a reference for the learned
#   models (not necessarily a ceiling, as the section shows);
# - the zero-shot returns of the trained models on the unseen test settings, beside the
#   paper's table, and what one episode of a light and a heavy unseen pendulum looks like.
#
# **You need** the pendulum family (chapter 1) and the trained models of the previous chapter
# (`cached_run` reloads them, or trains them if this chapter runs first). The symbols are those
# of the notation page: $H$ the planning horizon, $n_{\mathrm{cand}}$ and $n_{\mathrm{elite}}$
# CEM's candidates and elites, $E$ the ensemble size.

# %% tags=["hide-input"]
# %matplotlib inline
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import display

from ria_core import (
    PLATEAU_TOLERANCE,
    TEST_RETURNS,
    CEMConfig,
    CEMOptimizer,
    Config,
    RandomPolicy,
    TruePendulumModel,
    action_bounds,
    cached_run,
    check,
    collect,
    current_scale,
    get_family,
    iterations_to_plateau,
    load_results,
    load_return_curves,
    load_setting_returns,
    make_agent,
    method_colors,
    model_agent,
    pick_settings,
    planned_curve_points,
    plot_planner_budget,
    plot_return_curves,
    projected_run_seconds,
    read_iterations,
    read_metrics,
    run_dir_for,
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

# %% [markdown]
# ## The cross-entropy method
#
# {term}`CEM` {cite:p}`deboer2005tutorial` maximises a black-box function $J(x)$ over a box $[l, u]$
# without gradients. It keeps a Gaussian $\mathcal{N}(\mu, \sigma^2)$ (one mean and variance per
# coordinate) and repeats:
#
# 1. draw $n_{\mathrm{cand}}$ candidates $x_1, \dots, x_{n_{\mathrm{cand}}}$ from the Gaussian (the
#    variant of PETS, {cite:p}`chua2018deep`, truncates it at $\pm 2\sigma$ and shrinks $\sigma$
#    near the bounds, so every candidate is feasible);
# 2. score them, $J(x_c)$, and keep the $n_{\mathrm{elite}}$ best, the *elites*;
# 3. refit the Gaussian to the elites, smoothed with the old one:
#    $\mu \gets \alpha\,\mu + (1 - \alpha)\,\mathrm{mean}(\text{elites})$,
#    $\sigma^2 \gets \alpha\,\sigma^2 + (1 - \alpha)\,\mathrm{var}(\text{elites})$.
#
# After the last iteration the mean $\mu$ is the answer. `ria_core.planning.CEMOptimizer`
# knows nothing about reinforcement learning: it solves `n` independent problems of any shape at
# once, and its default `CEMConfig` is the paper's (200 candidates, 50 elites, 5 iterations,
# $\alpha = 0.1$). We let it find the higher of two bumps in the square $[-2, 2]^2$, recording
# every population it draws.

# %%
PEAKS = torch.tensor([[1.0, 0.8], [-1.0, -0.6]])
HEIGHTS = torch.tensor([1.0, 0.7])


def toy_objective(x):
    """Two Gaussian bumps: ``x [..., 2] -> [...]``; the global maximum is near PEAKS[0]."""
    sq = ((x[..., None, :] - PEAKS) ** 2).sum(-1)
    return (HEIGHTS * torch.exp(-sq / 0.5)).sum(-1)


toy_cfg = CEMConfig()
cem = CEMOptimizer(
    toy_cfg, torch.full((2,), -2.0), torch.full((2,), 2.0), torch.Generator().manual_seed(1)
)
populations = []


def recorded(cand):  # cand [n=1, P, 2] -> scores [1, P], keeping every population
    populations.append(cand[0].clone())
    return toy_objective(cand)


solution = cem.optimize(recorded, cem.middle[None])[0]
print("CEM config:", toy_cfg)
print("solution:", solution.numpy().round(3), "| objective:", float(toy_objective(solution)))

# %%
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
# The first population covers much of the square, and its elites split between the two bumps,
# slightly more of them on the higher one (the share printed above). Each refit centres the
# next population on the elites' mean and shrinks it (the standard deviations above fall from
# one iteration to the next), and the side with more elites pulls the mean its way, so the
# elites on the lower bump are left behind. CEM is a *local* search in this sense: had more of
# the first elites landed on the lower bump, it would have settled there.
# In MPC the "candidates" are whole action sequences and $J$ is their predicted return.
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
# The $P$ particles $p = 1, \dots, P$ follow PETS' *TS-$\infty$* propagation: each is bound to one
# ensemble member $e(p)$ for the whole horizon, so a candidate scores well only if it is good
# under every member's view of the dynamics. The paper (following CaDM {cite:p}`lee2020context`
# and TMCL {cite:p}`seo2020trajectory`) uses $H = 30$, $n_{\mathrm{cand}} = 200$ CEM candidates and
# $P = 20$ particles (`Config.for_scale("paper")`); this build uses `cfg.planner` (printed at the
# top). With `sample=False` (the default: the means of the Gaussians, as in the reference code) the
# particles of one member coincide, so the planner computes one per member.
#
# `MPCAgent` implements this for many environments at once, and sees no model: it is handed a
# *score function*, which gives the predicted return of every candidate. `ModelScorer(model,
# reward_fn, cfg.planner)` makes one from a dynamics model, and `model_agent(model, reward_fn,
# low, high, cfg.planner, seed)` builds both. Any object with `ensemble_size`,
# `planning_context(history)` (what it holds fixed over the horizon: z for a contextual model)
# and `predict_next_obs(obs, act, z)` can be planned with; a thin wrapper that counts the calls
# shows the shape of one planning step.


# %%
class CountingModel:
    """Wraps a planning model and counts its calls (and the rows of each prediction)."""

    def __init__(self, model):
        self.model, self.ensemble_size = model, model.ensemble_size
        self.context_calls, self.predict_rows = 0, []

    def planning_context(self, history):
        self.context_calls += 1
        return self.model.planning_context(history)

    def predict_next_obs(self, obs, act, z, sample=False):
        self.predict_rows.append(obs.shape[:-1])
        return self.model.predict_next_obs(obs, act, z, sample)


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
# One real step: one `planning_context`, and $H \times$ (CEM iterations) model steps, each on
# $E \times n \times n_{\mathrm{cand}}$ rows (members, environments, candidates): every candidate
# of every environment is rolled out in one batch. The true physics counted here has one
# "member" ($E = 1$, printed rows $[E, n \cdot n_{\mathrm{cand}}]$); a learned ensemble has one
# block of rows per member.
#
# ### What a real step costs at the paper's scale
#
# With the paper's planner one real step of one environment is $30 \times 5$ model steps on
# $5 \times 200$ rows: 150,000 evaluations of a 4 x 200 network, about $4 \cdot 10^{10}$
# floating-point operations. That arithmetic, not Python overhead, is what a CPU spends its
# time on, so planning many environments in one batch helps far less on a CPU than on a GPU.
# Two knobs of `PlannerConfig` matter here. `precision="bfloat16"` runs the model's matrix
# products in bfloat16: fast on CPUs with AMX or AVX512-BF16 and on GPUs, and candidate
# returns changed by about 0.3% on a random paper-sized model (`tests/test_planning.py`).
# `max_rows` splits large batches into cache-sized passes in float32. The stored benchmark
# below was measured by `python bench/planning_batched.py --steps 3 --repeats 2`
# (`bench/README.md` names the machine); it is read from its JSON file, not recomputed here.

# %%
bench_file = Path("..") / "bench" / "results" / "planning_batched.json"
if bench_file.exists():
    bench = json.loads(bench_file.read_text())
    print(
        f"device: {bench['device']}, {bench['torch_threads']} torch threads, torch {bench['torch']}"
    )
    display(
        pd.DataFrame(bench["results"])
        .set_index("mode")[["seconds_per_env_step", "env_steps_per_s"]]
        .assign(speedup=pd.Series(bench["speedup_over_one_at_a_time_float32"]))
        .round(3)
    )
else:
    print(f"no stored benchmark at {bench_file}")

# %% tags=["remove-cell"]
# On the stored (CPU) benchmark, batching the environments gains little in float32.
if bench_file.exists() and bench["device"] == "cpu":
    assert bench["speedup_over_one_at_a_time_float32"]["batched, float32"] < 2.0

# %% [markdown]
# ## A reference: planning with the true physics
#
# `TruePendulumModel` is gymnasium's pendulum written in torch. Given one $(m, l)$ per
# environment, its `planning_context` returns the true parameters, so the planner gets a perfect
# model of every test setting. This removes every *model* error and leaves only the *planner's*: a
# short horizon, few candidates, a stochastic search. It is the natural reference for the
# learned models, though not necessarily a ceiling (see below). We run it on exactly the test
# episodes that `cached_run` evaluated the learned models on (same settings, same seed, hence
# the same start states).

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
# Now the learned models plan in the same test settings, which none of them saw in training,
# with no adaptation step: $\hat z$ comes from the real history of the current episode only.
# `cached_run(..., evaluate=True)` has already run this evaluation
# (`ria_core.experiment.evaluation.evaluate_returns`) and stored the returns per setting, per test
# group (mean and standard deviation over the group's episodes) and overall. Groups 0 and 1 are the
# light and long pendulums, groups 2 and 3 the heavy and short ones (chapter 1).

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


def mean_std(mean, std):
    return f"{mean:.1f} ± {std:.1f}"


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

# %%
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
# cannot beat it has gained nothing from its model, and every return in the paper's table lies
# well above it. With `cfg.eval_settings` test settings and `cfg.eval_episodes_per_setting`
# episodes each, every group's mean and standard deviation come from the few episodes printed
# above the table: two at book scale (two settings per group, one episode each). The $\pm$ of
# two episodes is half the distance between their returns, not a spread to rely on, and a
# group's mean is the mean of two numbers. More episodes would cost a planner run per episode
# and method in every build of the book; the paper's protocol (`Config.for_scale("paper")`, and
# `ria sweep --scale paper`) evaluates ten episodes per test setting.
#
# Compare with the paper with care: its returns come from models trained with 20 iterations of
# MPC-collected data and 50 epochs per iteration, planned with a 30-step horizon and 200
# candidates, averaged over ten runs (RIA) and, in the reference code, ten episodes per test
# setting; this build trains far less (chapter 5), plans with a lighter planner, and reports
# one seed. Differences between our methods at this scale are not evidence either way; the
# paper's ordering (RIA above TMCL above CaDM above PETS) is what a paper-scale sweep
# (`ria sweep ... --scale paper`) would test.
#
# ### When the exact model is not enough
#
# An exact model with a poor return can only mean a planning failure. Per test setting, we set
# the true-physics returns beside two numbers from chapter 1: the largest angular acceleration
# the motor can give, $b\,u_{max}$ with $b = 3/(m l^2)$, and the gravity term $3g/(2l)$ it must
# beat to lift the pendulum straight up from the bottom. Where it cannot, the pendulum must be
# *pumped*, swung back and forth to gain energy, which takes longer than the planner looks
# ahead ($H$ = `cfg.planner.horizon` steps of 0.05 s).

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
# Read the lines above with the table: wherever the true-physics return is far below the best
# ones, the planner, not the model, has failed. The last lines say whether the worst of them
# is a pendulum that must be pumped, and on which settings, if any, the RIA agent beat the
# exact-model planner. That can happen: a learned model's errors change which plans look good,
# and a wrong model can stumble on a swing that a myopic exact planner never tries. So "true
# physics" bounds the cost of *model* error on average, not the return of every episode; the
# paper's longer horizon (30 steps) and larger population (200) reduce such planner failures.
#
# ## How big a planner?
#
# The paper's planner ($H = 30$, 200 candidates, 5 CEM iterations) costs about a second of CPU
# per real step of every environment with a learned model of this book's size, and a protocol
# that collects its data with MPC and evaluates every test setting pays that at every step.
# How much of it does the pendulum need? With the true physics a budget's return measures the
# planner alone. `bench/planner_budget.py` ran the true-physics planner on a 3 x 3 grid of
# training settings (mass and length in {0.75, 1.0, 1.25}) and on all 16 test settings, four
# episodes each from fixed seeds (the same start states for every budget), for 13 budgets
# $(H, n_{\mathrm{cand}}, \text{iterations})$, elites a quarter of the candidates; and it timed
# each budget planning 16 environments with a learned model of the book's networks, on one
# thread. We read the JSON that `nice python bench/planner_budget.py` wrote
# (`bench/results/planner_budget.json`; `bench/README.md` names the machine). The changes are
# against the paper planner's mean return, $(R - R_{\mathrm{paper}}) / |R_{\mathrm{paper}}|$,
# with the standard error of the paired per-episode differences.

# %%
budget_file = Path("..") / "bench" / "results" / "planner_budget.json"
budget = json.loads(budget_file.read_text())
budget_rows = {b["name"]: b for b in budget["budgets"]}


def change_text(b, split):
    """A budget's change against the paper planner on ``split``, with its standard error."""
    return f"{b['change_vs_paper'][split]:+.1%} ± {b['change_se'][split]:.1%}"


print(
    f"{budget['processor']}, torch {budget['torch']}, {budget['torch_threads']} thread, "
    f"{budget['date']}; {budget['episodes_per_setting']} episodes per setting"
)
display(
    pd.DataFrame(
        {
            "H/cand/iter": f"{b['horizon']}/{b['population']}/{b['iterations']}",
            "s per step (model)": round(b["model_cpu_s_per_env_step"], 3),
            "x paper (seconds)": round(b["model_cost_vs_paper"], 2),
            "train return": round(b["returns"]["train"]["mean"], 1),
            "test return": round(b["returns"]["test"]["mean"], 1),
            "train change": change_text(b, "train"),
            "test change": change_text(b, "test"),
        }
        for b in budget["budgets"]
    ).set_index("H/cand/iter")
)
fig = plot_planner_budget(budget, title="true-physics MPC on pendulum: return against cost")
plt.show()
print("the rule:", budget["rule"], f"(tolerance {budget['tolerance']:.0%})")
print("cheapest within tolerance:", budget["cheapest_within_tolerance"])

# %% tags=["remove-cell"]
_paper_b = budget_rows[budget["paper_budget"]]
_ch = {n: b["change_vs_paper"] for n, b in budget_rows.items()}
_se = {n: b["change_se"] for n, b in budget_rows.items()}
_h = {n: b["horizon"] for n, b in budget_rows.items()}
assert (_paper_b["horizon"], _paper_b["population"], _paper_b["iterations"]) == (30, 200, 5)
assert len(budget_rows) == 13 and budget["episodes_per_setting"] == 4
assert len(budget["settings"]["train"]) == 9 and len(budget["settings"]["test"]) == 16
assert {s["mass"] for s in budget["settings"]["train"]} == {0.75, 1.0, 1.25}
assert {s["length"] for s in budget["settings"]["train"]} == {0.75, 1.0, 1.25}
# "about a second of CPU per real step" for the paper planner, learned book-sized model
assert 0.7 < _paper_b["model_cpu_s_per_env_step"] < 1.3, _paper_b["model_cpu_s_per_env_step"]
assert budget["cost_model"]["envs_batched"] == 16 and budget["torch_threads"] == 1

# %% [markdown]
# What the table and the figure show:
#
# - **The horizon is the knob that matters.** Every horizon under 30 loses more than 10% of the
#   paper planner's return on the training settings, and no number of candidates makes up for
#   it: at $H = 20$, 200 candidates do no better than 50. At $H = 30$ or 40 every budget of the
#   grid stays within 3% of the paper's there, down to 50 candidates and 3 iterations at about a
#   fifth of its cost.
# - **The test settings ask for more.** There every budget but the paper's own loses more than
#   8%, and a longer horizon loses more than a third. With four episodes per setting the
#   standard errors are a few percent: the loss of 100 candidates with 5 iterations at $H = 30$
#   is within 1.5 of them, the other budgets at $H = 30$ lie 2.5 or more below.
# - **So by the rule, within 3% on both splits, the choice is the paper planner itself**: no
#   cheaper budget of the grid qualifies. The cheapest budget within 3% on the training
#   settings alone, where MPC collects its data, is $H = 30$ with 50 candidates and 3
#   iterations; it is the planner of the `returns` preset (`Config.for_scale("returns")`),
#   which accepts its loss on the test settings for a fifth of the cost.
# - **The seconds are one timed step per budget**, and they follow the model evaluations per
#   step ($H \times n_{\mathrm{cand}} \times$ iterations $\times E$) except at 30/50/3: it
#   reads the same seconds as 40/50/3 and 20/100/3, which make a third more evaluations
#   (30,000 against 22,500) and agree with each other. One timed step is a noisy clock; the
#   rule orders budgets by evaluations and uses the seconds only to break ties, so the choice
#   does not depend on it. By evaluations, 30/50/3 costs 15% of the paper planner.
#
# Why the test settings resist a cheap planner shows per setting: no single horizon suits them
# all.

# %%
_cols = {"20/100/3": "H20 P100 I3", "30/200/5 (paper)": "H30 P200 I5"}
_cols.update({"30/50/3": "H30 P50 I3", "40/100/3": "H40 P100 I3"})
per_setting_budget = pd.DataFrame(
    {
        "mass": [s["mass"] for s in budget["settings"]["test"]],
        "length": [s["length"] for s in budget["settings"]["test"]],
        **{
            label: [
                round(budget_rows[name]["returns"]["test"]["per_setting"][str(s["id"])])
                for s in budget["settings"]["test"]
            ]
            for label, name in _cols.items()
        },
    },
    index=pd.Index([s["id"] for s in budget["settings"]["test"]], name="test setting"),
)
display(per_setting_budget)
returns_planner = Config.for_scale("returns").planner
print("returns preset's planner:", returns_planner)

# %% tags=["remove-cell"]
# "Every horizon under 30 loses more than 10% on the training settings"
assert all(_ch[n]["train"] < -0.10 for n in _ch if _h[n] < 30), _ch
# "at H = 20, 200 candidates do no better than 50"
assert _ch["H20 P200 I3"]["train"] <= _ch["H20 P50 I3"]["train"]
# "At H = 30 or 40 every budget stays within 3% there"
assert all(_ch[n]["train"] >= -0.03 for n in _ch if _h[n] >= 30), _ch
# "down to 50 candidates and 3 iterations at about a fifth of its cost"
assert 0.15 < budget_rows["H30 P50 I3"]["model_cost_vs_paper"] < 0.25
# "every budget but the paper's loses more than 8% on the test settings"
assert all(_ch[n]["test"] < -0.08 for n in _ch if n != "H30 P200 I5"), _ch
# "a longer horizon loses more than a third"
assert all(_ch[n]["test"] < -1 / 3 for n in _ch if _h[n] > 30), _ch
# "standard errors of a few percent; 100/5 within 1.5 of them, the other H 30 budgets 2.5+"
assert all(0.01 < _se[n]["test"] < 0.07 for n in _ch if _h[n] == 30 and n != "H30 P200 I5")
assert -_ch["H30 P100 I5"]["test"] < 1.5 * _se["H30 P100 I5"]["test"]
for _n in ("H30 P100 I3", "H30 P100 I2", "H30 P50 I3"):
    assert -_ch[_n]["test"] > 2.5 * _se[_n]["test"], (_n, _ch[_n], _se[_n])
# "by the rule the choice is the paper planner"; the train-only choice is the returns planner
assert budget["chosen"]["name"] == "H30 P200 I5" == budget["paper_budget"]
_cheap = budget["cheapest_within_tolerance"]
assert _cheap["train"] == "H30 P50 I3" and _cheap["test"] == "H30 P200 I5", _cheap
_t = budget_rows[_cheap["train"]]
assert (returns_planner.horizon, returns_planner.cem.population) == (30, 50)
assert (returns_planner.cem.iterations, returns_planner.cem.elites) == (3, _t["elites"])
# "one timed step per budget"; "the same seconds as 40/50/3 and 20/100/3, a third more
# evaluations"; "the rule orders by evaluations"; "15% of the paper planner by evaluations"
assert budget["cost_model"]["steps_timed"] == 1
_ev = {n: b["evaluations_per_env_step"] for n, b in budget_rows.items()}
_sec = {n: b["model_cpu_s_per_env_step"] for n, b in budget_rows.items()}
assert _ev["H40 P50 I3"] == _ev["H20 P100 I3"] == 30_000 and _ev["H30 P50 I3"] == 22_500
for _n in ("H40 P50 I3", "H20 P100 I3"):
    assert abs(_sec["H30 P50 I3"] / _sec[_n] - 1) < 0.02, _sec
assert budget["rule"].startswith("the cheapest budget (model evaluations per env step")
assert _ev["H30 P50 I3"] / _ev["H30 P200 I5"] == 0.15

# %% [markdown]
# The horizon is a length of time, $H \times 0.05$ s, and the right one depends on the
# pendulum. The two shortest test pendulums (length 0.2, which swing fastest) earn more with
# $H = 20$ than with the paper's 30, and less again with 40; the light, long ones (mass 0.4 to
# 0.7, length 1.3 to 1.8), which must be pumped, need the long horizon: each of them loses with
# $H = 20$ and gains with 40. A budget cheaper than the paper's loses on one kind or the other,
# and the test settings, far from the training box in both directions, hold both kinds.
#
# **bfloat16.** The planner's `precision="bfloat16"` runs the model's matrix products in
# bfloat16. The true physics has none, so its plans and returns are exactly unchanged (the
# bench checked it; `tests/test_oracle.py` too); what bfloat16 would change is a learned model's
# arithmetic. On the bench's CPU, which has no bfloat16 units, it is emulated: the bench
# measured a learned book-scale model's planner step about 14 times slower in bfloat16 (the
# first line below), while the decisions barely moved (in states of real test episodes, a
# trained book-scale `ria` model's candidate returns differed by well under 1% in the median
# and the elites were nearly the same), so on such a CPU float32 is the only sensible choice
# (`precision="auto"` picks it). The batching benchmark earlier in this chapter was measured
# on another machine, where bfloat16 ran about twice as fast as float32 (the second line):
# only a CPU with native bfloat16 units does that.

# %%
print(
    "planner step, bfloat16 / float32 time, planner-budget bench: "
    f"{budget['bfloat16']['first_action']['bfloat16_over_float32']:.1f}x"
)
if bench_file.exists():
    speedups = bench["speedup_over_one_at_a_time_float32"]
    bf16_gain = speedups["batched, bfloat16"] / speedups["batched, float32"]
    print(f"batched planning, bfloat16 speed-up over float32, batching bench: {bf16_gain:.1f}x")

# %% tags=["remove-cell"]
if bench_file.exists():
    assert 1.5 < bf16_gain < 2.5, speedups  # "about twice as fast"
_ps = per_setting_budget
_short = _ps.index[_ps["length"] == 0.2]
_long_light = _ps.index[(_ps["mass"] >= 0.4) & (_ps["mass"] <= 0.7) & (_ps["length"] >= 1.3)]
assert len(_short) == 2 and len(_long_light) == 6
assert (_ps.loc[_short, "20/100/3"] > _ps.loc[_short, "30/200/5 (paper)"]).all()
assert (_ps.loc[_short, "40/100/3"] < _ps.loc[_short, "30/200/5 (paper)"]).all()
assert (_ps.loc[_long_light, "20/100/3"] < _ps.loc[_long_light, "30/200/5 (paper)"]).all()
assert (_ps.loc[_long_light, "40/100/3"] > _ps.loc[_long_light, "30/200/5 (paper)"]).all()
_bf = budget["bfloat16"]
assert _bf["oracle"]["max_abs_episode_difference"] == 0.0
assert not _bf["native_bfloat16_on_this_cpu"]
assert 10 < _bf["first_action"]["bfloat16_over_float32"] < 20, _bf["first_action"]
assert _bf["candidate_returns"]["median_relative_difference"] < 0.01
assert _bf["candidate_returns"]["mean_elite_overlap"] > 0.9

# %% [markdown]
# ## How many iterations? A pilot, read by a rule fixed before it ran
#
# The `returns` preset (`Config.for_scale("returns")`) runs Algorithm 1 with the planner just
# chosen: iteration 0 collects 5 episodes with random actions, every later iteration 5 more
# with the MPC agent in freshly drawn training settings, and the model trains on all the data
# so far, with the study's networks, losses, $\beta$ and $M = 5$. How many iterations does a
# fair zero-shot return need? We read it from return curves (test return after each
# iteration, the paper's Figure 4), by a rule fixed before any curve was run: **the smallest
# number of iterations after which `ria`'s curve stays within 10% of its best point**
# (`iterations_to_plateau`), capped by a budget of 20 minutes a run.
#
# The pilot: `ria` and `pets`, seed 0, eight iterations, each curve point on 4 test settings
# (the first of each group), then the final evaluation on all 16, stored in
# `results/returns_pilot/` (`ria sweep --scale returns --envs pendulum --methods ria,pets
# --seeds 0 --iterations 8 --curve-settings 4 --curve-every 1 --out results/returns_pilot`,
# run at commit 460934c, clean tree, where the same knobs were spelt `--set iterations=8`;
# `curve_every=1`, a point after every iteration, was the preset's only curve then):

# %% tags=["hide-input"]
PILOT = Path("..") / "results" / "returns_pilot"
pilot_curves = load_return_curves(PILOT)
pilot_curves = pilot_curves[pilot_curves["env"] == "pendulum"]
display(plot_return_curves(PILOT, "pendulum"))
plt.close("all")
pilot_table = pilot_curves.pivot_table(index="iteration", columns="method", values="test_return")
display(pilot_table.round(0))
plateau = {m: iterations_to_plateau(pilot_table[m].to_numpy()) for m in pilot_table}
for m, (n, rising) in plateau.items():
    print(
        f"{m}: iterations by the rule: "
        + ("none (the curve leaves the band again)" if n is None else str(n))
        + (", best point the last: a lower bound" if rising else "")
    )
pilot_runs = load_results(PILOT).set_index("method")
pilot_final = {m: float(pilot_runs.loc[m, "test_return"]) for m in ("ria", "pets")}
print(
    "final return on all 16 test settings: "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_final.items())
    + f" (paper: RIA {TEST_RETURNS['pendulum']['RIA']:.1f}, "
    + f"PETS {TEST_RETURNS['pendulum']['PETS']:.1f})"
)
pilot_settings = load_setting_returns(PILOT).pivot_table(
    index="setting", columns="method", values="test_return"
)
ria_ahead = int((pilot_settings["ria"] > pilot_settings["pets"]).sum())
print(f"ria's return above pets' in {ria_ahead} of the {len(pilot_settings)} test settings")
pilot_minutes = {}
for m in ("ria", "pets"):
    _it = read_iterations(run_dir_for(PILOT, "pendulum", m, 0))
    _parts = {
        part: sum(i.get(f"{part}_seconds") or 0.0 for i in _it)
        for part in ("collect", "train", "return")
    }
    _metrics = read_metrics(run_dir_for(PILOT, "pendulum", m, 0))
    _parts["final"] = _metrics["wall_time"]["evaluate_returns"]
    pilot_minutes[m] = {k: round(v / 60, 1) for k, v in _parts.items()}
display(pd.DataFrame(pilot_minutes).T.rename(columns={"return": "curve points"}))

# %% tags=["remove-cell"]
assert PLATEAU_TOLERANCE == 0.1  # "within 10% of its best point"
assert len(pilot_table) == 8 and set(pilot_table) == {"ria", "pets"}
assert (pilot_curves["settings"].iloc[:-1] == 4).all() or (pilot_curves["settings"] == 4).all()
assert plateau["ria"] == (8, True), plateau  # "at least 8: its best point is its last"
assert plateau["pets"][0] is None, plateau  # "leaves the band again"
assert pilot_table["pets"].idxmax() < 7  # pets' best before the last iteration
assert pilot_final["ria"] > pilot_final["pets"]
assert ria_ahead == len(pilot_settings) == 16
_total = {m: sum(v.values()) for m, v in pilot_minutes.items()}
assert all(t > 40 for t in _total.values()), _total  # "over 40 minutes a run", "twice the budget"
assert all(v["collect"] + v["return"] > 2 * v["train"] for v in pilot_minutes.values())

# %% [markdown]
# What the pilot shows, and what it does not:
#
# - **`ria`'s curve was still rising at the eighth iteration**: its best point is its last, so
#   the rule asks for at least 8 iterations and cannot yet say how many more. `pets` reached
#   its best point earlier and fell out of the 10% band again, so the rule gives no count for
#   it; one seed and 4 settings per point make each point noisy.
# - On all 16 test settings after eight iterations, `ria` earned more than `pets` in every
#   setting, and both lie near the paper's figures (printed). That is one seed of each: not a
#   verdict, which needs the stored table's seeds and the paired intervals of chapter 8.
# - **The cost decides the protocol.** A pilot run took over 40 minutes of one core (the last
#   table, in minutes; the runs shared the machine with other jobs, so these are upper
#   bounds), and planning, the MPC collection and the curve points, took most of it, not the
#   training. What a run costs on a machine that does nothing else is measured next.
#
# `python bench/returns_cost.py` ran the `returns` preset for two iterations on an otherwise
# idle machine, one thread, and timed each phase from the run's own clocks
# (`bench/results/returns_cost.json`); every iteration after the first costs the same, so the
# phases project the cost of a run of $N$ iterations, with a curve point after each iteration
# (the figure above) or without (only the final evaluation on every test setting):

# %% tags=["hide-input"]
cost = json.loads((Path("..") / "bench" / "results" / "returns_cost.json").read_text())
print(
    f"{cost['processor']}, {cost['threads']} thread, {cost['date']}; "
    f"curve points on {cost['curve_settings']} settings, final evaluation on "
    f"{cost['test_settings']}"
)
phase_minutes = {
    k: round(v / 60, 1) for k, v in cost["seconds"].items() if k != "whole run, measured"
}
display(pd.DataFrame(phase_minutes, index=["minutes"]))
projection = pd.DataFrame(cost["projection"]).T.astype(float).round(1)
projection.index = projection.index.astype(int).rename("iterations")
display(projection.T)
fits = {
    label: int(projection.index[projection[label] <= cost["budget_minutes"]].max())
    for label in projection.columns
}
print(f"most iterations within {cost['budget_minutes']:.0f} minutes: {fits}")

# %% tags=["remove-cell"]
_cols = list(projection.columns)
_with, _without = _cols[0], _cols[1]
assert "with a curve point" in _with and "without" in _without
assert cost["threads"] == 1 and cost["test_settings"] == 16 and cost["budget_minutes"] == 20
_ph = cost["seconds"]
# "planning, not training, takes most of it": collection and a curve point each cost more
# than an iteration's training, and the final evaluation more than any other phase
assert _ph["MPC collection"] > 2 * _ph["train"] and _ph["curve point"] > 2 * _ph["train"]
assert _ph["final evaluation"] > max(_ph["MPC collection"], _ph["curve point"])
assert fits[_with] == 3 and fits[_without] == 5, fits  # the bullets below
assert projection.loc[8, _with] > 35 and projection.loc[8, _without] > 25
assert _ph["final evaluation"] / 60 > 6  # "more than 6 minutes"

# %% [markdown]
# So within the 20 minutes a run has, the protocol affords **3 iterations with a curve point
# after each, or 5 with only the final evaluation**; the final evaluation on all 16 test
# settings, one episode each, takes more than 6 minutes by itself. The rule asks for at least
# 8 iterations, which would cost more than 35 minutes with the curve and more than 25 without.
# The budget and the rule cannot both hold with this planner. What the stored returns table
# gives up, fewer iterations than the curve asks for, a curve on fewer points, a cheaper
# planner, or a longer budget, is a choice that has to be made and stated before its runs.

# %% [markdown]
# ## The protocol of the returns table, and how it will be read (fixed before its runs)
#
# **The choice: fewer iterations, and a curve on fewer points.** A cheaper planner would
# change what every return means (the budget above was chosen as the cheapest one the true
# physics says costs nothing), and a longer budget would not fit the table's 40 runs on two
# cores. So the `returns` preset runs **5 iterations**, with a curve point after iterations 0
# and 2 on 4 test settings (one per group, `curve_every=2`, `curve_settings=4`) and the last
# point read from the final evaluation in the same 4 settings; that final evaluation plans in
# all 16 test settings, one episode each, and gives the table its returns; the
# episodes (their seeds) are the same for every method. Its cost, projected from the measured
# phases above (`projected_run_seconds`):

# %% tags=["hide-input"]
chosen = Config.for_scale("returns")
chosen_minutes = projected_run_seconds(cost["seconds"], chosen) / 60
print(
    f"returns preset: {chosen.iterations} iterations, {planned_curve_points(chosen)} planned "
    f"curve points on {chosen.curve_settings} settings (curve_every={chosen.curve_every}), "
    f"final evaluation on all 16: {chosen_minutes:.1f} minutes of one core"
)
pilot_at_chosen = pilot_table.loc[chosen.iterations - 1]
print(
    f"the pilot after iteration {chosen.iterations - 1} (4 settings): "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_at_chosen.items())
    + "; after iteration 7: "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_table.iloc[-1].items())
)

# %% tags=["remove-cell"]
assert chosen.iterations == 5 and planned_curve_points(chosen) == 2
assert chosen.curve_every == 2 and chosen.curve_settings == 4 and chosen.eval_settings is None
assert chosen.eval_episodes_per_setting == 1
assert 20 < chosen_minutes < 21.5  # "about 21 minutes, 5% over the 20"
assert chosen.iterations < plateau["ria"][0]  # fewer than the rule asks for
assert pilot_at_chosen["ria"] > pilot_at_chosen["pets"]
assert pilot_table["ria"].iloc[-1] > pilot_at_chosen["ria"]  # ria still climbs after it

# %% [markdown]
# About 21 minutes of one core, 5% over the budget: the one overrun we accept, for a curve
# with three points instead of none. **What it gives up:** the table compares the methods
# after 5 iterations of Algorithm 1 (5 random-action and 20 MPC episodes), where the pilot's
# `ria` curve was still climbing (printed: its return rose further by iteration 7). It
# measures which method plans best from a small amount of data on unseen dynamics, not
# which one ends highest; the paper's Table 1 is read after 20 iterations of 10 episodes.
# A method that learns more slowly but ends higher would rank lower here than in the paper.
#
# **How the table will be read, decided now.** For each comparison the paper ranks (RIA
# above no-intervention, CaDM, TMCL with and without its adaptation, and PETS), the paired
# difference of the mean test return, RIA minus the other method, over the seeds both ran
# (the same data seed and evaluation episodes per seed); a 95% Student-t interval, corrected
# with Holm's method over those five comparisons, the machinery of chapter 8. The verdict:
# **agrees** with the paper when the corrected interval lies above zero, **contradicts** it
# when below, **undecided** otherwise; RIA against the true-label oracle is shown and not
# ranked, as the paper calls them comparable. Seeds: 10 for `ria`, 5 for every other method
# (`results/returns.sh`); while fewer are stored, chapter 8 says how many each verdict rests
# on. The spread of returns over settings and episodes that chapter 8 prints says what the
# paper's 10 episodes per setting would add.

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

# %%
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
# The two episodes show the failure modes that the returns average over; the lines printed
# under the figure say whether each agent holds its pendulum upright ($|\theta| < 0.5$) over
# the last second of the window. Where the RIA agent's curve departs from the exact-model
# planner's (overshooting, falling back, swinging through the top), the learned model's error
# on this unseen setting, chapter 5's open-loop curves, is what the agent pays for. The
# returns in the legends are for these `CLOSE_UP_STEPS` steps only.
#
# ## Exercises
#
# ### Exercise 1: the cost of one CEM call
#
# How many candidates does one call of `CEMOptimizer.optimize` score, for one problem, with the
# toy configuration `toy_cfg` (and `min_var = 0`, so no early stop)? Store it in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # One population per iteration.
    answer_1 = toy_cfg.population * toy_cfg.iterations

# %%
scored = sum(len(pop) for pop in populations)
if check("answer_1", answer_1, scored, hint="one population per iteration"):
    print(f"{answer_1} candidates per call")

# %% [markdown]
# ### Exercise 2: model rows per real step
#
# With this build's planner (`cfg.planner`) and a model of `E = cfg.model.ensemble_size`
# members planning `n = 2` environments, how many rows in total (summed over all calls) does
# `predict_next_obs` see in one real step of `MPCAgent.act`, with `sample=False`? Store the
# number in `answer_2`; the check counts them with `CountingModel` around a true-physics model
# with `E` identical members.

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # H model steps per CEM iteration, each on E x n x population rows.
    E, n = cfg.model.ensemble_size, 2
    answer_2 = cfg.planner.horizon * cfg.planner.cem.iterations * E * n * cfg.planner.cem.population

# %%
E_2 = cfg.model.ensemble_size
counter_2 = CountingModel(TruePendulumModel(ensemble_size=E_2))
agent_2 = model_agent(counter_2, spec.reward_fn, low, high, cfg.planner, seed=0)
agent_2.reset(2)
agent_2.act(obs[:2], history[:2])
counted = sum(int(np.prod(rows)) for rows in counter_2.predict_rows)
hint_2 = "every step of the horizon, every CEM iteration, every candidate, every member"
if check("answer_2", answer_2, counted, hint=hint_2):
    print(f"{counted} rows per real step for E = {E_2}, n = 2")

# %% [markdown]
# ### Exercise 3: how good is the exact-model planner?
#
# The reward is $-(\theta^2 + 0.1\,\dot\theta^2 + 0.001\,u^2)$ per step. A pendulum that hangs
# still for a whole episode earns about $-\pi^2$ per step. Using `returns["zero torque"]` and
# `returns["true physics"]`, compute the fraction of the way from "hang still" to a perfect
# score of 0 that the true-physics planner covers on the test settings:
# $1 - R_\text{true} / R_\text{zero}$. Store it in `answer_3`.

# %%
answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    answer_3 = 1 - returns["true physics"]["mean"] / returns["zero torque"]["mean"]

# %%
expected_3 = 1 - oracle_returns["mean"] / returns["zero torque"]["mean"]
hint_3 = 'the "mean" of the two returns, in 1 - R_true / R_zero'
if check("answer_3", answer_3, expected_3, hint=hint_3):
    hang = -(np.pi**2) * spec.episode_length
    print(
        f"{answer_3:.2f} (zero torque: {returns['zero torque']['mean']:.0f},"
        f" hanging still exactly: {hang:.0f})"
    )

# %% [markdown]
# ## Summary
#
# - CEM maximises a black-box objective by sampling a Gaussian, keeping the elites and refitting;
#   `CEMOptimizer` solves many problems at once and defaults to the paper's settings.
# - The MPC agent infers $\hat z$ once per real step from the real history, scores candidate
#   action sequences by their predicted return under the model and the known reward, with
#   TS-$\infty$ particles bound to ensemble members, and executes the first action.
# - Planning with the true physics (`TruePendulumModel`) removes model error and leaves the
#   planner's own: on a pendulum that must be pumped, a short horizon can fail even with the
#   exact model (the lines printed with the table say where it did at this scale). Zero torque
#   is the floor.
# - `cached_run(..., evaluate=True)` reports the learned models' zero-shot returns per test
#   group and overall; at book scale they are one seed of small runs, so their ordering is not
#   the paper's evidence, which came from far longer training and a stronger planner.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sec. 4 (planning, Table 1).
# - {cite:t}`chua2018deep` (PETS): CEM with truncated sampling, TS-$\infty$ particles.
# - {cite:t}`deboer2005tutorial`: the cross-entropy method.
# - {cite:t}`lee2020context` (CaDM): the pendulum protocol and the PETS numbers the paper
#   copies.
# - {cite:t}`maciejowski2002predictive`: MPC.
