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
# # Dynamics families: one task, many physics
#
# **You will learn**
#
# - what *dynamics generalization* asks of a model-based agent;
# - the six environment families of the paper, and how `ria_core.envs` builds them;
# - how the same actions lead to different trajectories under different physical parameters;
# - why the test settings are *out of distribution*: extrapolation, not interpolation.
#
# **You need** basic reinforcement learning (states, actions, rewards, episodes), a little
# mechanics (mass, length, damping) and the gymnasium `reset` / `step` interface.

# %% tags=["hide-input"]
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from ria_core import (
    check,
    current_scale,
    families,
    get_family,
    make,
    solutions_enabled,
)

SCALE = current_scale()
# Fewer MuJoCo steps in the smoke test; the pictures keep their meaning.
CHEETAH_STEPS = 40 if SCALE == "smoke" else 100
print("scale:", SCALE)

# %% [markdown]
# ## What "dynamics generalization" means
#
# A model-based agent learns a model $f(s_t, a_t) \approx s_{t+1}$ of its environment and plans
# with it. In the real world the dynamics are rarely fixed: a robot carries loads of different
# mass, its joints wear and gain friction, a motor breaks. We write the transition as
# $p(s_{t+1} \mid s_t, a_t; Z)$ where $Z$ (`params` in the code) are physical factors, such as
# a mass and a length, that stay fixed during an episode but change between episodes.
#
# The agent **never observes $Z$**. During training it meets many values of $Z$ (the *train
# settings*); at test time it must act well under values it has never seen (the *test
# settings*, see {term}`setting`). A model that ignores $Z$ can only predict the average
# behaviour; RIA instead infers a {term}`context` vector $\hat z$ from the last few transitions
# of the current episode, and learns without any label of $Z$ which episodes share the same
# dynamics.
#
# The paper {cite:p}`guo2022relational` evaluates this on six *families*. Each is a standard
# environment whose physical parameters are changed at every reset:

# %%
for name, spec in families().items():
    print(
        f"{name:19s} Z = {', '.join(spec.param_names):14s}"
        f" train {len(spec.settings('train')):3d} test {len(spec.settings('test')):2d}"
        f" obs {spec.obs_dim:2d} act {spec.act_dim:2d} T = {spec.episode_length:4d}"
    )
    print(f"    {spec.description}")

# %% [markdown]
# ## One environment, a new setting every episode
#
# `make(name, split, seed)` returns a gymnasium {cite:p}`towers2024gymnasium` environment.
# Each `reset` draws one setting uniformly from the split's list, with the environment's own
# seeded generator. The setting and its index (`env_id`) come back in `info`; they are there
# for evaluation and analysis only: RIA itself never reads them.

# %%
env = make("pendulum", split="train", seed=0)
for _ in range(4):
    obs, info = env.reset()
    print(f"env_id {info['env_id']:3d}  params {info['params']}  obs {np.round(obs, 3)}")

# %% [markdown]
# The pendulum is gymnasium's `Pendulum-v1` with its mass $m$ and length $l$ changed. It starts
# hanging down ($\theta \approx \pi$; $\theta = 0$ is upright), observes
# $[\cos\theta, \sin\theta, \dot\theta]$ and is rewarded for swinging up and balancing:
# $r = -(\theta^2 + 0.1\,\dot\theta^2 + 0.001\,u^2)$. Its equation of motion (a uniform rod) is
#
# $$\ddot\theta = \frac{3g}{2l}\sin\theta + \frac{3}{m l^2}\,u .$$
#
# So the length sets how fast the pendulum swings by itself, and $m l^2$ sets how strongly a
# torque $u$ accelerates it.

# %% [markdown]
# ## The same actions under different physics
#
# We replay one action sequence under several settings. `reset(seed=..., options={"params":
# ...})` pins a setting for one episode; the same seed gives the same start state, so any
# difference between the curves is due to the physics alone.


# %%
def rollout(env, actions, seed, params):
    """Observations ``[T+1, ds]`` of ``actions [T, da]`` from a seeded reset in ``params``."""
    obs, _ = env.reset(seed=seed, options={"params": params})
    return np.array([obs] + [env.step(act)[0] for act in actions])


def angle_from_bottom(obs):
    """Pendulum angle ``[T]`` measured from the hanging position, continuous over time."""
    # theta - pi has sine -sin(theta) and cosine -cos(theta); unwrap removes 2 pi jumps.
    return np.unwrap(np.arctan2(-obs[:, 1], -obs[:, 0]))


pendulum = make("pendulum")
dt = 0.05
steps = 120
seconds = np.arange(steps + 1) * dt
free = np.zeros((steps, 1), np.float32)
push = np.zeros((steps, 1), np.float32)
push[:15] = 2.0  # a full-torque push, then let go

# Lengths in blues, masses in oranges: the two panels vary different parameters, so their
# curves must not share colours; one legend below the figure names all six.
fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), layout="constrained")
free_angles, push_angles = {}, {}
for length, colour in zip((0.5, 1.0, 1.5), plt.cm.Blues([0.45, 0.7, 0.95]), strict=True):
    obs = rollout(pendulum, free, seed=1, params={"mass": 1.0, "length": length})
    free_angles[length] = angle_from_bottom(obs)
    axes[0].plot(seconds, free_angles[length], color=colour, label=f"l = {length} (left)")
for mass, colour in zip((0.5, 1.0, 1.5), plt.cm.Oranges([0.45, 0.7, 0.95]), strict=True):
    obs = rollout(pendulum, push, seed=1, params={"mass": mass, "length": 1.0})
    push_angles[mass] = angle_from_bottom(obs)
    axes[1].plot(seconds, push_angles[mass], color=colour, label=f"m = {mass} (right)")
axes[0].set(title="no torque, m = 1: length sets the period", xlabel="time (s)")
for ax in axes:
    ax.set_ylabel("angle from the bottom (rad)")
axes[1].set(title="same push, l = 1: mass sets the response", xlabel="time (s)")
fig.legend(loc="outside lower center", ncols=6, fontsize=8)
plt.show()


def half_periods(angle):
    """Number of sign changes of the angle from the bottom: two per period of the swing."""
    return int(np.sum(np.sign(angle[1:]) != np.sign(angle[:-1])))


# %% tags=["remove-cell"]
# The titles' claims: a longer pendulum swings more slowly (fewer sign changes in the same
# time); the same push moves a lighter pendulum further.
assert half_periods(free_angles[0.5]) > half_periods(free_angles[1.0])
assert half_periods(free_angles[1.0]) > half_periods(free_angles[1.5])
peaks = [np.abs(push_angles[m]).max() for m in (0.5, 1.0, 1.5)]
assert peaks[0] > peaks[1] > peaks[2], peaks

# %% [markdown]
# The MuJoCo {cite:p}`todorov2012mujoco` families behave the same way, in more dimensions.
# Below, one open-loop gait (the back leg's joints follow $\sin(2\pi \cdot 1.5\,t)$, the front
# leg's the opposite phase) drives HalfCheetah with all its body masses scaled. Its forward
# velocity (`qvel[0]`, which is observation index 8) and the distance it covers soon differ.

# %%
cheetah = make("halfcheetah")
cheetah_time = np.arange(CHEETAH_STEPS) * 0.05
wave = np.sin(2 * np.pi * 1.5 * cheetah_time)[:, None]
gait = np.concatenate([np.repeat(wave, 3, 1), np.repeat(-wave, 3, 1)], 1).astype(np.float32)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
distance = {}
for mass, colour in zip((0.5, 1.0, 1.5), plt.cm.Oranges([0.45, 0.7, 0.95]), strict=True):
    obs = rollout(cheetah, gait, seed=0, params={"mass": mass, "damping": 1.0})
    velocity = obs[1:, 8]
    distance[mass] = np.cumsum(velocity) * 0.05
    axes[0].plot(cheetah_time, velocity, color=colour, label=f"mass x {mass}")
    axes[1].plot(cheetah_time, distance[mass], color=colour, label=f"mass x {mass}")
axes[0].set(xlabel="time (s)", ylabel="forward velocity (m/s)", title="HalfCheetah, same gait")
axes[1].set(xlabel="time (s)", ylabel="distance (m)", title="distance covered")
axes[1].legend()
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# "The distance it covers soon differs": apart by more than 5 cm at the end, for every pair.
ends = sorted(d[-1] for d in distance.values())
assert min(np.diff(ends)) > 0.05, ends

# %% [markdown]
# A single model trained on all these curves at once, without knowing which setting produced
# which, would blur them together. That is the problem RIA addresses.
#
# ## Train and test settings
#
# Each family has a train list and a test list. For the pendulum the train settings are the
# grid $m, l \in \{0.75, 0.80, \dots, 1.25\}$ (121 settings). The test settings come in four
# groups that pair extreme values: light with long, heavy with short.

# %%
spec = get_family("pendulum")
train, test = spec.settings("train"), spec.settings("test")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
for ax, name, (x_key, y_key) in [
    (axes[0], "pendulum", ("mass", "length")),
    (axes[1], "halfcheetah", ("mass", "damping")),
]:
    fam = get_family(name)
    tr, te = fam.settings("train"), fam.settings("test")
    ax.scatter([s[x_key] for s in tr], [s[y_key] for s in tr], s=12, c="k", label="train")
    for g, group in enumerate(fam.test_groups):
        ax.scatter(
            [te[i][x_key] for i in group],
            [te[i][y_key] for i in group],
            s=45,
            marker="x",
            label=f"test group {g}",
        )
    ax.set(xlabel=x_key, ylabel=y_key, title=name, xlim=(0, 2), ylim=(0, 2))
    ax.set_aspect("equal")
axes[0].legend(loc="upper right", fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# :::{note}
# The paper's table lists only the test *values* of each parameter (e.g. pendulum masses
# $\{0.2, 0.4, 0.5, 0.7, 1.3, 1.5, 1.6, 1.8\}$ and the same lengths), which could be read as
# all 64 combinations. The authors' code pairs them into the four groups drawn above, and
# `ria_core` follows the code. The paper's lists are kept in
# `ria_core.envs.settings.TEST_SETS_PAPER`.
# :::
#
# ## Why the test settings are out of distribution
#
# Every test value of $m$ and $l$ lies outside the range of the train values, so a model must
# *extrapolate*. But what the dynamics feel is not $m$ and $l$ separately: it is the two
# coefficients of the equation of motion, the free-swing frequency $\omega = \sqrt{3g/(2l)}$
# and the torque gain $b = 3/(m l^2)$ (angular acceleration per unit of torque). We measure
# $b$ from the environment itself: one step with $u = 1$ minus one step with $u = 0$, from the
# same state, changes $\dot\theta$ by $b\,\Delta t$.


# %%
def measured_gain(params, seed=0):
    """Torque gain b (rad/s^2 per unit torque), measured from one environment step."""
    one = rollout(pendulum, np.ones((1, 1), np.float32), seed, params)
    zero = rollout(pendulum, np.zeros((1, 1), np.float32), seed, params)
    return (one[1, 2] - zero[1, 2]) / dt


def frequency(params, g=10.0):
    """Small-angle free-swing frequency sqrt(3 g / (2 l)) (rad/s) of gym's rod pendulum."""
    return np.sqrt(3 * g / (2 * params["length"]))


train_gain = [measured_gain(s) for s in train]
train_freq = [frequency(s) for s in train]
print(f"train: b in [{min(train_gain):.2f}, {max(train_gain):.2f}]")
print(f"train: free-swing frequency in [{min(train_freq):.2f}, {max(train_freq):.2f}] rad/s")
test_gain = {g: [measured_gain(test[i]) for i in group] for g, group in enumerate(spec.test_groups)}
test_freq = {g: [frequency(test[i]) for i in group] for g, group in enumerate(spec.test_groups)}
fig, ax = plt.subplots(figsize=(6.5, 4.2))
ax.scatter([frequency(s) for s in train], train_gain, s=12, c="k", label="train")
for g in test_gain:
    print(
        f"test group {g}: b in [{min(test_gain[g]):.2f}, {max(test_gain[g]):.2f}], "
        f"frequency in [{min(test_freq[g]):.2f}, {max(test_freq[g]):.2f}] rad/s"
    )
    ax.scatter(test_freq[g], test_gain[g], s=45, marker="x", label=f"test group {g}")
ax.set(xscale="log", yscale="log", xlabel="free-swing frequency (rad/s), log scale")
ax.minorticks_off()
ax.set_xticks([3, 4, 5, 6, 8], labels=["3", "4", "5", "6", "8"])
ax.set_yticks([2, 5, 10, 20, 40], labels=["2", "5", "10", "20", "40"])
ax.set(ylabel="torque gain 3/(m l^2), log scale")
ax.set_title("pendulum settings, as the dynamics see them")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()

# %%
gain_factor = max(test_gain[3]) / max(train_gain)
print(f"largest torque gain of group 3 / largest of the train settings: {gain_factor:.1f}")

# %% tags=["remove-cell"]
# The paragraph below, checked on the settings (they do not depend on the scale).
low_m, high_m = min(s["mass"] for s in train), max(s["mass"] for s in train)
low_l, high_l = min(s["length"] for s in train), max(s["length"] for s in train)
for s in test:
    assert not low_m <= s["mass"] <= high_m and not low_l <= s["length"] <= high_l, s
for g in (0, 1):
    assert min(train_gain) <= min(test_gain[g]) and max(test_gain[g]) <= max(train_gain), g
    assert max(test_freq[g]) < min(train_freq), g
for g in (2, 3):
    assert min(test_freq[g]) > max(train_freq), g
assert any(b <= max(train_gain) for b in test_gain[2])  # group 2: partly inside
assert any(b > max(train_gain) for b in test_gain[2])
assert min(test_gain[3]) > max(train_gain)
assert 6.5 < gain_factor < 6.7, gain_factor
# Group 3: heavier than every train setting, yet a smaller m l^2 than any, and its largest gain
# is m = 1.6, l = 0.2's 46.9.
_inertia = [s["mass"] * s["length"] ** 2 for s in train]
for i in spec.test_groups[3]:
    assert test[i]["mass"] > high_m and test[i]["mass"] * test[i]["length"] ** 2 < min(_inertia)
_top = max(spec.test_groups[3], key=lambda i: measured_gain(test[i]))
assert test[_top] == {"mass": 1.6, "length": 0.2}, test[_top]
assert abs(max(test_gain[3]) - 46.9) < 0.05, test_gain[3]

# %% [markdown]
# Out of distribution does not mean "new in every respect". Every test mass and every test
# length lies outside the train range, but the dynamics feel only the two coefficients. In test
# groups 0 and 1 (light and long) the small mass and the long arm cancel: their torque gain lies
# *inside* the train range, but they swing more slowly than any train pendulum. Groups 2 and 3
# (heavy and short) swing faster than anything seen in training; group 2's torque gain is partly
# inside the train range, and group 3 reacts to torque more strongly than any train setting, up
# to the factor printed above (6.6). Heavy does not mean hard to move here: in group 3 the very
# short arm outweighs the large mass, $m l^2$ (the rod's inertia, up to the factor 1/3) is
# smaller than in any train setting, and the same motor swings it harder than any train
# pendulum, a strong motor for its pendulum rather than a weak one (group 3's largest gain,
# 46.9, belongs to $m = 1.6$, $l = 0.2$). So every test setting leaves the train range in at least
# one of the two coefficients, and none is a mere interpolation. A model that has simply
# memorised the train settings is wrong on all of them; one that has learned how a context
# $\hat z$ shapes the dynamics has a chance.
#
# ### Exercise 1: how far out are the test masses?
#
# Using `get_family("pendulum").settings(...)`, count the pendulum **test** settings whose mass
# is smaller than every **train** mass. Store the count in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    smallest_train_mass = min(s["mass"] for s in spec.settings("train"))
    answer_1 = sum(s["mass"] < smallest_train_mass for s in spec.settings("test"))

# %%
if check("answer_1", answer_1, 8, hint="look at the masses of test groups 0 and 1"):
    print(f"{answer_1} test settings are lighter than every train setting")

# %% [markdown]
# ### Exercise 2: the length in the free swing
#
# Without torque and for small angles, the pendulum's angular frequency is
# $\omega = \sqrt{3g / (2l)}$ with $g = 10$. Measure the free-swing period $T$ (in seconds) of
# the pendulum with $m = 1$, $l = 1.8$ (a test length), with `rollout(pendulum, free, seed=1,
# params=...)` and `angle_from_bottom` as in the figure above. Hint: the angle from the bottom
# changes sign twice per period. Store it in `answer_2`.

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    obs = rollout(pendulum, free, seed=1, params={"mass": 1.0, "length": 1.8})
    angle = angle_from_bottom(obs)
    sign_changes = np.flatnonzero(np.sign(angle[1:]) != np.sign(angle[:-1]))
    answer_2 = 2 * np.mean(np.diff(sign_changes)) * dt

# %%
expected = 2 * np.pi / np.sqrt(3 * 10 / (2 * 1.8))
hint_2 = "two sign changes per period; steps times dt gives seconds"
if check("answer_2", answer_2, expected, tol=0.1, hint=hint_2):
    print(f"T = {answer_2:.2f} s (small-angle theory {expected:.2f} s)")

# %% [markdown]
# ### Exercise 3: find the broken joint by experiment
#
# In *Cripple HalfCheetah*, one of the six joints (0 `bthigh`, 1 `bshin`, 2 `bfoot`,
# 3 `fthigh`, 4 `fshin`, 5 `ffoot`) ignores its action. The environment below hides which one.
# Find it by interaction only (no peeking at `info`): from the same seeded reset, compare the
# observations after a step that moves one joint with a step that moves none. Store the joint
# index in `answer_3`. This is, in miniature, what a context encoder must do: infer the hidden
# $Z$ from how the system reacts.

# %%
mystery = make("cripple_halfcheetah", split="test", seed=7)
_, hidden_info = mystery.reset()  # the answer is in hidden_info: do not look


def observe_after(joint, seed=3):
    """Observation after one step that moves only ``joint`` (None: no joint) in the hidden
    setting."""
    act = np.zeros(6, np.float32)
    if joint is not None:
        act[joint] = 1.0
    mystery.reset(seed=seed, options={"params": hidden_info["params"]})
    return mystery.step(act)[0]


answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    baseline = observe_after(None)
    effect = [np.abs(observe_after(j) - baseline).max() for j in range(6)]
    answer_3 = int(np.argmin(effect))
    print("largest change of the observation per joint:", np.round(effect, 4))

# %%
hint_3 = "not that one: the crippled joint is the one whose torque changes the observation least"
if check("answer_3", answer_3, hidden_info["params"]["crippled_joint"], hint=hint_3):
    print(f"joint {answer_3} is crippled")

# %% [markdown]
# ## Summary
#
# - Dynamics generalization: the transition depends on hidden factors $Z$ that change between
#   episodes; train on some values of $Z$, act well on other, unseen values.
# - `ria_core.envs.make(name, split, seed)` builds one of six families (`pendulum`,
#   `halfcheetah`, `cripple_halfcheetah`, `ant`, `slim_humanoid`, `hopper`); every reset draws
#   a setting from the split; `info["params"]` and `info["env_id"]` say which, for evaluation.
# - Each family's `reward_fn(obs, act, next_obs)` is the environment's own reward as a batched
#   torch function, which the planner uses.
# - The test settings lie outside the train range, and pair extremes (light with long, heavy
#   with short). What the dynamics feel is a pair of coefficients: every pendulum test setting
#   leaves the train range in at least one of them (groups 0 and 1 swing more slowly than any
#   train pendulum, with a torque gain inside the train range; groups 2 and 3 swing faster, and
#   group 3's torque gain is up to 6.6 times the largest seen in training).
# - The hidden $Z$ can be inferred from how the system responds to actions, which is what the
#   context encoder of the next chapters learns to do without labels.
