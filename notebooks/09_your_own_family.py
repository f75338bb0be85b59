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
# # Your own dynamics family
#
# This chapter adds a new dynamics family to `ria_core` and runs RIA on it, unchanged. The
# example is a mass on a spring whose mass and stiffness vary. You write it as an ordinary
# gymnasium environment, describe it in a `FamilySpec`, register it, then train, analyse the
# contexts and plan in test settings the model never saw.

# %% tags=["hide-input"]
# %matplotlib inline
import time

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from gymnasium.utils.env_checker import check_env
from IPython.display import display

from ria_core import (
    Config,
    FamilySpec,
    RandomPolicy,
    chapter_card,
    check,
    check_form,
    cluster_scores,
    collect,
    collect_contexts,
    current_scale,
    evaluate_returns,
    families,
    get_family,
    grid,
    make,
    plot_embedding,
    positive,
    probe_r2,
    register_family,
    solutions_enabled,
    train,
    variance_decomposition,
)

SCALE = current_scale()
print("scale:", SCALE)

# %% tags=["remove-input"]
chapter_card("09_your_own_family")

# %% [markdown]
# **Core:** this chapter is for extenders, and optional on the main path. If you read it, the
# environment, `FamilySpec` and the training call are its core; the contexts and zero-shot
# returns can wait.
#
# **You will learn** what `ria_core` needs to know about a dynamics family (a gymnasium
# environment whose physics can change, a batched reward for the planner, train and test
# settings), how to check and register one, and how to train and analyse RIA on it.
#
# **You need** the gymnasium {cite:p}`towers2024gymnasium` `Env` interface (`reset`, `step`,
# spaces), Newton's second law for a spring, and chapters 5 and 7 (training and the cluster
# analysis).

# %% [markdown]
# ## A mass on a spring
#
# A block of mass $m$ is held by a spring of stiffness $K_0 \kappa$ (with $K_0 = 4$ N/m, so
# that $\kappa$ is a dimensionless scale around 1; not to be confused with the
# {term}`history length` $k$) and a damper $c = 0.5$ N s/m, with no gravity or friction.
# The agent pushes it with a force $F = F_{\max}\, a$, $a \in [-1, 1]$, and must bring it to the
# target position $x^* = 1$ and hold it there:
#
# $$
# m \ddot x = -K_0 \kappa\, x - c\, \dot x + F_{\max}\, a, \qquad
# r = -\big((x - x^*)^2 + 0.1\, \dot x^2 + 0.01\, a^2\big).
# $$
#
# Holding the block at $x^*$ takes the constant force $K_0 \kappa x^*$, that is the action
# $a = K_0 \kappa x^* / F_{\max}$. So **the right action depends on the hidden stiffness**. How
# fast the block answers a push depends on the hidden mass: the free oscillation has the
# angular frequency $\omega = \sqrt{K_0 \kappa / m}$. A model that does not infer $(m, \kappa)$
# from the recent transitions must hedge between them. That is the situation RIA is for.
#
# The environment below is ordinary gymnasium code: the part you write for your own system.
# It is the one place in the book where a chapter defines its own class, because writing it is
# the lesson. It integrates the equation with semi-implicit Euler steps of $\Delta t = 0.05$ s,
# starts near rest around the origin, and never terminates (the family sets the episode
# length). The reward is computed from the state *before* the step, as in gymnasium's
# Pendulum.

# %%
DT = 0.05  # s per step
K0 = 4.0  # N/m: the spring constant at stiffness scale kappa = 1
DAMPING = 0.5  # N s/m
MAX_FORCE = 8.0  # N at action 1
TARGET = 1.0  # m
LIMITS = np.array([10.0, 20.0], np.float32)  # bounds of position (m) and velocity (m/s)


class SpringEnv(gym.Env):
    """A mass-spring-damper driven by a force; observation ``[x, x_dot]``, action ``[a]``."""

    metadata = {"render_modes": []}

    def __init__(self, mass: float = 1.0, stiffness: float = 1.0) -> None:
        self.observation_space = gym.spaces.Box(-LIMITS, LIMITS, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.set_params(mass, stiffness)
        self.state = np.zeros(2)

    def set_params(self, mass: float, stiffness: float) -> None:
        """Change the physics in place (takes effect from the next step)."""
        self.mass, self.stiffness = float(mass), float(stiffness)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)  # seeds self.np_random
        self.state = self.np_random.uniform([-0.3, -0.3], [0.3, 0.3])
        return self.state.astype(np.float32), {}

    def step(self, action):
        a = float(np.clip(action[0], -1.0, 1.0))
        x, v = self.state
        reward = -((x - TARGET) ** 2 + 0.1 * v**2 + 0.01 * a**2)
        accel = (MAX_FORCE * a - K0 * self.stiffness * x - DAMPING * v) / self.mass
        v = v + DT * accel  # semi-implicit Euler: new velocity first,
        x = x + DT * v  # then the position with the new velocity
        self.state = np.clip([x, v], -LIMITS, LIMITS)
        return self.state.astype(np.float32), float(reward), False, False, {}


# gymnasium's own checker: spaces, seeding, reset/step signatures and dtypes.
check_env(SpringEnv(), skip_render_check=True)
print("SpringEnv passes gymnasium's check_env")

# %% [markdown]
# ## The reward for the planner
#
# The MPC planner scores thousands of imagined action sequences at once. So it needs the
# reward as a batched torch function
# `reward_fn(obs [..., D_s], act [..., D_a], next_obs [..., D_s]) -> [...]`, with $D_s$ and
# $D_a$ the state and action dimensions. It must be exactly the environment's reward: the
# planner optimises this function, not the real one. Exercise 1 checks it on a real rollout.


# %%
def spring_reward(obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """SpringEnv's reward, batched: from the state before the step and the clipped action."""
    del next_obs
    x, v = obs[..., 0], obs[..., 1]
    a = act[..., 0].clamp(-1.0, 1.0)
    return -((x - TARGET) ** 2 + 0.1 * v**2 + 0.01 * a**2)


# %% [markdown]
# ## Train and test settings
#
# The {term}`training settings <training setting>` are a 3 x 3 grid of mass and stiffness
# scales around 1. Test settings pair extremes, as the paper's pendulum test groups do: light
# with stiff (a fast spring) and heavy with soft (a slow one). Both lie outside the training
# range in $\omega$ and in each parameter. The grid is small to keep this chapter cheap.

# %%
FAMILY = "spring"
train_settings = grid({"mass": [0.75, 1.0, 1.25], "stiffness": [0.75, 1.0, 1.25]})
test_groups = [
    [{"mass": 0.5, "stiffness": 1.5}, {"mass": 0.6, "stiffness": 1.6}],  # light and stiff
    [{"mass": 1.5, "stiffness": 0.5}, {"mass": 1.6, "stiffness": 0.6}],  # heavy and soft
]
test_settings = [s for group in test_groups for s in group]

# The free angular frequency sqrt(K0 kappa / m) of a setting (rad/s).
omega = lambda setting: np.sqrt(K0 * setting["stiffness"] / setting["mass"])  # noqa: E731

train_omega = [omega(s) for s in train_settings]
print(f"train omega in [{min(train_omega):.2f}, {max(train_omega):.2f}] rad/s")
for g, group in enumerate(test_groups):
    print(f"test group {g}: omega", ", ".join(f"{omega(s):.2f}" for s in group))

# %% tags=["remove-cell"]
# Every test setting lies outside the training range in omega and in each parameter.
for _s in test_settings:
    assert not min(train_omega) <= omega(_s) <= max(train_omega), _s
    for _name in ("mass", "stiffness"):
        _values = [t[_name] for t in train_settings]
        assert not min(_values) <= _s[_name] <= max(_values), (_s, _name)

# %% [markdown]
# ## The family: `FamilySpec` and `register_family`
#
# A `FamilySpec` ties it together: the parameter names, both splits, the episode length, the
# sizes, the reward, and a factory that builds an environment for one setting. An optional
# `set_params` changes the physics in place, so `make` need not rebuild the environment at
# every reset. `validate_params` rejects impossible settings (`positive` checks for strictly
# positive parameters). `register_family` adds the family to the registry; `overwrite=True`
# lets this cell run again after you edit it.

# %%
spec = FamilySpec(
    name=FAMILY,
    param_names=("mass", "stiffness"),
    train_settings=train_settings,
    test_settings=test_settings,
    test_groups=[[0, 1], [2, 3]],  # indices into test_settings
    episode_length=100,  # 5 s
    obs_dim=2,
    act_dim=1,
    reward_fn=spring_reward,
    env_factory=lambda params: SpringEnv(params["mass"], params["stiffness"]),
    set_params=lambda env, params: env.set_params(params["mass"], params["stiffness"]),
    validate_params=positive(FAMILY, "mass", "stiffness"),
    description="mass-spring-damper, mass and stiffness scaled; reach and hold x = 1",
)
register_family(spec, overwrite=True)
print(sorted(families()))

# The family's environment redraws a setting at every reset; check it too.
check_env(make(FAMILY, seed=0), skip_render_check=True)
env = make(FAMILY, split="test", seed=0)
for _ in range(3):
    obs, info = env.reset()
    print(f"env_id {info['env_id']}  params {info['params']}  obs {np.round(obs, 3)}")

# %% [markdown]
# A family registered in a notebook lives in that notebook's Python process only.
#
# :::{admonition} Using the family from the command line
# :class: dropdown
# To use it from the `ria` command line or in other notebooks, put the environment, the reward
# and the `register_family` call in a module and import it first. The built-in families
# register themselves when `ria_core.envs` is imported.
# :::
#
# ## The same push under different physics
#
# As in chapter 1, we replay one action sequence (a constant push at half force) from the same
# start in several settings ({numref}`fig-ch9-push`). It shows what the context encoder has to
# pick up. The stiffness sets the level the block swings about, $x = F / (K_0 \kappa)$ (dotted
# lines; it has not settled there after 5 s). Both the stiffness and the mass set how fast it
# swings: the first peak comes later for a softer spring and for a heavier block.

# %% mystnb={"figure": {"caption": "One constant push at half force, replayed from the same start. Left: three stiffness scales; right: three masses. Dotted lines: the level the block swings about, F / (K0 κ).", "name": "fig-ch9-push"}, "image": {"alt": "Two panels of position against time over 5 seconds: damped oscillations whose level falls with stiffness (left) and whose first peak comes later for a heavier block (right)."}}
push = np.full((100, 1), 0.5, np.float32)
seconds = np.arange(101) * DT
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), layout="constrained")
positions = {}
for ax, key, values in (
    (axes[0], "stiffness", (0.5, 1.0, 1.6)),
    (axes[1], "mass", (0.5, 1.0, 1.6)),
):
    for value in values:
        params = {"mass": 1.0, "stiffness": 1.0, key: value}
        obs, _ = env.reset(seed=1, options={"params": params})
        xs = np.array([obs[0]] + [env.step(a)[0][0] for a in push])
        positions[key, value] = xs
        line = ax.plot(seconds, xs, label=f"{key} = {value}")[0]
        # The level it swings about: the push balanced by the spring.
        level = MAX_FORCE * push[0, 0] / (K0 * params["stiffness"])
        ax.axhline(level, color=line.get_color(), ls=":", lw=1)
    ax.set(xlabel="time (s)", ylabel="position x (m)", title=f"same push, {key} varies")
    ax.legend()
plt.show()

# %% tags=["remove-cell"]
# The time (s) of the first local maximum of a position curve.
first_peak = lambda xs: float(np.argmax(np.diff(np.sign(np.diff(xs))) < 0) + 1) * DT  # noqa: E731

_soft_to_stiff = [positions["stiffness", v] for v in (0.5, 1.0, 1.6)]
_light_to_heavy = [positions["mass", v] for v in (0.5, 1.0, 1.6)]
_level = [xs[-20:].mean() for xs in _soft_to_stiff]  # the last second
assert _level[0] > _level[1] > _level[2], _level
assert [first_peak(xs) for xs in _soft_to_stiff] == sorted(
    (first_peak(xs) for xs in _soft_to_stiff), reverse=True
)
_peaks = [first_peak(xs) for xs in _light_to_heavy]
assert _peaks[0] < _peaks[1] < _peaks[2], _peaks

# %% [markdown]
# ## Training RIA on the new family
#
# Nothing about training is specific to a family: `Config.for_scale(env=FAMILY)` gives the
# current scale's preset for it, and `train` runs Algorithm 1 {cite:p}`guo2022relational`,
# minimising the prediction loss over a mini-batch of $B$ samples (the paper writes $N$ for our $B$)
#
# $$
# \mathcal{L}^{pred}_{\theta,\phi} = -\frac{1}{B} \sum_{i=1}^{B}
#   \log \hat f\big(s_{t+1}^i \mid s_t^i, a_t^i, g(\tau^i_{t-k:t-1}; \phi); \theta\big)
# \tag{1}
# $$
#
# together with the intervention relation loss (eq. 6) and the dist loss, as for the pendulum.
# To keep this chapter cheap, we derive a smaller configuration from the preset: at most three
# iterations, and random-action collection.
#
# We call `train` directly rather than `cached_run`. The cache is keyed by the configuration
# and the *library's* code, not by this notebook's environment. After you edit `SpringEnv`, a
# cached run would silently belong to the old physics.

# %%
base = Config.for_scale(env=FAMILY, method="ria")
cfg = base.replace(iterations=min(base.iterations, 3), collect="random")
print(
    f"{cfg.iterations} iterations x {cfg.episodes_per_iteration} episodes, "
    f"{cfg.epochs_per_iteration} epochs per iteration (at most {cfg.max_steps_per_epoch} steps)"
)
start = time.perf_counter()
result = train(cfg, progress=False)
took = time.perf_counter() - start
steps = sum(int(row["steps"]) for row in result.losses)
print(f"trained in {took:.0f} s: {len(result.dataset)} transitions, {steps} gradient steps")

# %% mystnb={"figure": {"caption": "RIA's training losses on the spring family, per epoch over all iterations: the prediction loss (nll), the intervention relation loss and the dist loss.", "name": "fig-ch9-losses"}, "image": {"alt": "Line plot of three mean losses (nll, relation, dist) against the epoch."}}
losses = pd.DataFrame(result.losses)
fig, ax = plt.subplots(figsize=(6.5, 3.4), layout="constrained")
for term in ("nll", "relation", "dist"):
    ax.plot(np.arange(len(losses)), losses[term], label=term)
ax.set(xlabel="epoch (over all iterations)", ylabel="mean loss", title=f"RIA on {FAMILY}")
ax.legend()
plt.show()

# %% [markdown]
# ## What the contexts learned
#
# Exactly as in chapter 7. `collect_contexts` rolls out random-action episodes in the settings
# `analysis_settings` picks (five training settings, the first test setting of each group), and
# encodes their history windows. `cluster_scores` runs K-means against the true settings.
# `probe_r2` reads the true (log) mass and stiffness linearly from $\hat z$ on held-out
# episodes. `variance_decomposition` measures how much of $\hat z$'s variance the setting
# explains. {numref}`fig-ch9-pca` shows the contexts.

# %%
contexts = collect_contexts(result, "both", episodes_per_setting=2, seed=0)
Z, labels, params = contexts
scores = cluster_scores(Z, labels, seed=0)
r2 = probe_r2(Z, params, contexts.param_names, groups=contexts.traj_ids, seed=0)
shares = variance_decomposition(Z, labels, contexts.traj_ids)
display(
    pd.DataFrame(
        {
            **scores,
            **{f"R² {k}": v for k, v in r2.items()},
            **{f"{k} share": v for k, v in shares.items()},
        },
        index=[f"ria on {FAMILY}"],
    )
    .round(3)
    .T  # one row per score, so the table fits the page
)

# %% mystnb={"figure": {"caption": "PCA of the contexts ẑ that RIA learned on the spring family, coloured by setting; crosses are the test settings.", "name": "fig-ch9-pca"}, "image": {"alt": "Scatter plot of the contexts on two principal axes, one colour per setting, test settings as crosses."}}
fig = plot_embedding(
    Z, labels, method="pca", is_test=contexts.is_test, label_names=contexts.names, seed=0
)
fig.axes[0].set_title(f"PCA of z_hat, RIA on {FAMILY} ({SCALE} scale)")
plt.show()

# %% tags=["remove-cell"]
assert steps <= 500, steps  # "a few hundred at most"
assert steps == cfg.gradient_steps(spec.episode_length), steps

# %% [markdown]
# These scores come from this chapter's short training (a few hundred gradient steps at most,
# printed above), not from a model trained to convergence. Raise `iterations` and
# `epochs_per_iteration` in the configuration (or run at `RIA_SCALE=paper`) to see how far the
# clusters form with more training.
#
# ## Zero-shot returns
#
# Finally the agent. `evaluate_returns` plans with CEM/MPC through the trained model and the
# family's `reward_fn`, in test settings the model never saw. There is no adaptation: the
# context comes from the episode's own history. We plan one episode in one test setting per
# group. A reference point costs nothing: the return of doing nothing ($a = 0$) in the same
# settings.
#
# :::{admonition} The planner's caps
# :class: dropdown
# Planning is the expensive part, so we cap the preset's planner: a horizon of at most 10, at
# most 32 candidates, 8 elites and 2 CEM iterations (printed below). A preset already within a
# cap keeps its value. The particles stay a multiple of the ensemble size, as the TS-inf
# propagation of PETS {cite:p}`chua2018deep` requires.
# :::

# %%
light = {
    "horizon": min(cfg.planner.horizon, 10),
    "cem": {
        "population": min(cfg.planner.cem.population, 32),
        "elites": min(cfg.planner.cem.elites, 8),
        "iterations": min(cfg.planner.cem.iterations, 2),
    },
}
eval_cfg = cfg.replace(
    planner=light, eval_settings=len(spec.test_groups), eval_episodes_per_setting=1
)
start = time.perf_counter()
print(
    "planner here:",
    eval_cfg.planner.horizon,
    "steps,",
    eval_cfg.planner.cem.population,
    "candidates,",
    eval_cfg.planner.cem.elites,
    "elites,",
    eval_cfg.planner.cem.iterations,
    "CEM iterations",
)
summary, trajectories = evaluate_returns(result.model, eval_cfg, seed=10_000)
print(f"planned {summary['episodes']} test episodes in {time.perf_counter() - start:.0f} s")

# The do-nothing reference: uniform actions in [0, 0], that is a = 0 everywhere.
zero = collect(
    FAMILY,
    "test",
    len(trajectories),
    RandomPolicy(np.zeros(1), np.zeros(1), seed=0),
    seed=10_000,
    env_ids=[t.env_id for t in trajectories],
)
table = pd.DataFrame(
    [
        {
            "setting": " ".join(f"{k}={v:g}" for k, v in t.params.items()),
            "RIA + MPC": t.episode_return,
            "do nothing": z.episode_return,
        }
        for t, z in zip(trajectories, zero, strict=True)
    ]
)
display(table.round(1))

# %% [markdown]
# ## Exercises
#
# **Exercise 1.** A wrong `reward_fn` is the easiest bug to make in a new family, and a silent
# one: the planner happily optimises the wrong objective. Roll out one random-action episode
# with `collect(FAMILY, "train", 1, RandomPolicy(low, high, seed=0), seed=0)`. It returns a
# list of trajectories with `.obs`, `.act`, `.next_obs` and the environment's rewards `.rew`.
# Evaluate `get_family(FAMILY).reward_fn` on it, and store the largest absolute difference from
# the environment's rewards in `answer_1`, a float.

# %%
low, high = env.action_space.low, env.action_space.high
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    traj = collect(FAMILY, "train", 1, RandomPolicy(low, high, seed=0), seed=0)[0]
    predicted = get_family(FAMILY).reward_fn(
        torch.as_tensor(traj.obs), torch.as_tensor(traj.act), torch.as_tensor(traj.next_obs)
    )
    answer_1 = float(np.abs(predicted.numpy() - traj.rew).max())

# %%
check_form("answer_1", answer_1, kind=float, low=0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
_traj = collect(FAMILY, "train", 1, RandomPolicy(low, high, seed=0), seed=0)[0]
_predicted = spring_reward(
    torch.as_tensor(_traj.obs), torch.as_tensor(_traj.act), torch.as_tensor(_traj.next_obs)
)
expected_1 = float(np.abs(_predicted.numpy() - _traj.rew).max())
assert expected_1 < 1e-4, expected_1  # the family's reward_fn is the environment's reward
hint_1 = "the largest |reward_fn(obs, act, next_obs) - traj.rew| over the episode"
check("answer_1", answer_1, expected_1, tol=1e-6, hint=hint_1)

# %% [markdown]
# **Exercise 2.** In the heavy, soft test setting `{"mass": 1.6, "stiffness": 0.6}`, which
# **constant** action $a$ makes the block settle at $x = x^* = 1$? Find it by experiment. Run
# `env` (the family's test env from above) with `env.reset(seed=0, options={"params": ...})`
# and a constant action for a long time (say 1000 steps, 50 s). Adjust $a$ until the final
# position is 1, e.g. by using that the final position is proportional to $a$. Store it in
# `answer_2`, a float in $[-1, 1]$. Then compare it with the formula of the first section.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    env.reset(seed=0, options={"params": {"mass": 1.6, "stiffness": 0.6}})
    for _ in range(1000):
        obs = env.step(np.array([0.5], np.float32))[0]
    answer_2 = 0.5 * TARGET / float(obs[0])  # the settled position is proportional to the force

# %%
check_form("answer_2", answer_2, kind=float, low=-1, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_2 = K0 * 0.6 * TARGET / MAX_FORCE
hint_2 = "the settled position is proportional to a; scale a so that it is 1"
check("answer_2", answer_2, expected_2, tol=0.01, hint=hint_2)

# %% [markdown]
# **Question 3 (interpretation).** Suppose a dynamics model ignored $\hat z$ and learned one
# average spring over the training grid. What constant action would it pick to hold the block
# at $x^* = 1$, and what would happen in the heavy, soft test setting? Why does RIA's context
# help here, and what would it still need to get right in a setting outside the training
# range? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# An average spring ($\kappa = 1$) calls for $a = K_0 x^* / F_{\max} = 0.5$. The heavy, soft
# setting ($\kappa = 0.6$) needs $a = 0.3$ (Exercise 2), so the block would settle near
# $0.5 / 0.3 \approx 1.67$, far past the target. A context that encodes the stiffness lets the
# model predict that the block drifts further under the same push, so the planner pushes less.
# Outside the training range ($\kappa$ from 0.75 to 1.25) the context must also extrapolate, which
# clustering scores on the training settings do not show.
#
# *Grading:* full credit gives both actions (0.5 and 0.3) or the overshoot, and says the
# context must carry the stiffness (and extrapolate beyond the training grid); half credit for
# the qualitative argument only.
# :::

# %% tags=["remove-cell"]
# The numbers of Question 3's model answer.
assert K0 * 1.0 * TARGET / MAX_FORCE == 0.5 and round(K0 * 0.6 * TARGET / MAX_FORCE, 10) == 0.3
assert round(0.5 / 0.3, 2) == 1.67
assert {s["stiffness"] for s in train_settings} == {0.75, 1.0, 1.25}

# %% [markdown]
# ## Summary
#
# - A dynamics family is a `FamilySpec`: parameter names, train and test settings (with test
#   groups), episode length, sizes, a batched torch `reward_fn` equal to the environment's
#   reward, an `env_factory` for one setting and optionally an in-place `set_params`.
# - Write the environment as an ordinary `gymnasium.Env`, check it (and the family's env from
#   `make`) with `check_env`, and `register_family(spec, overwrite=True)`.
# - From then on everything works unchanged: `Config.for_scale(env=...)`, `train`,
#   `collect_contexts` and the cluster analysis, `evaluate_returns`.
# - Check the `reward_fn` against the environment's rewards on a real rollout: the planner only
#   ever sees the function.
# - A notebook-defined family is not part of the library's code version, so train it with
#   `train` (not `cached_run`), or move it into a module.
#
# ## References
#
# - {cite:t}`guo2022relational`: Algorithm 1, eqs. 1 and 6.
# - {cite:t}`towers2024gymnasium`: the `Env` API and `check_env`.
# - {cite:t}`chua2018deep` (PETS): the ensemble and the CEM/MPC planner with a known reward.
