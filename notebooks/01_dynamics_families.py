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
# A model-based agent learns how its environment moves, then plans with that model. This chapter
# shows why one model is not enough when the physics change between episodes. You will meet the
# paper's six families of environments, watch the same actions produce different motions, and
# see why the test settings ask a model to extrapolate.

# %% tags=["hide-input"]
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from ria_core import (
    PENDULUM_DT,
    angle_from_bottom,
    chapter_card,
    check,
    check_form,
    current_scale,
    families,
    free_swing_frequency,
    get_family,
    make,
    observe_after,
    replay_actions,
    sign_changes,
    solutions_enabled,
    torque_gain,
)

SCALE = current_scale()
# Fewer MuJoCo steps in the smoke test; the pictures keep their meaning.
CHEETAH_STEPS = 40 if SCALE == "smoke" else 100
print("scale:", SCALE)

# %% tags=["remove-input"]
chapter_card("01_dynamics_families")

# %% [markdown]
# **Core:** all sections; the HalfCheetah figure and the note on the paper's test lists can be
# skimmed on a first reading.
#
# **You need** basic reinforcement learning (states, actions, episodes), a little mechanics (mass,
# length) and the gymnasium `reset` / `step` interface.

# %% [markdown]
# ## What "dynamics generalization" means
#
# We write the transition as $p(s_{t+1} \mid s_t, a_t; Z)$. Here $Z$ (`params` in the code) are
# physical factors, such as a mass and a length. They stay fixed within an episode and change
# between episodes, and the agent **never observes them**. It trains on some values of $Z$
# (the *train settings*) and must act well on unseen ones (the *test settings*, see
# {term}`setting`). RIA infers a {term}`context` vector $\hat z$ from the last few transitions
# of the episode, and learns without labels which episodes share the same dynamics.
#
# The paper {cite:p}`guo2022relational` uses six *families*: standard environments whose
# physical parameters change at every reset. `make(name, split, seed)` builds one as a gymnasium
# environment {cite:p}`towers2024gymnasium`. The setting of each reset comes back in `info`, for
# evaluation only: RIA never reads it.

# %%
for name, spec in families().items():
    print(
        f"{name:19s} Z = {', '.join(spec.param_names):14s}"
        f" train {len(spec.settings('train')):3d} test {len(spec.settings('test')):2d}"
        f" obs {spec.obs_dim:2d} act {spec.act_dim:2d} T = {spec.episode_length:4d}"
    )
env = make("pendulum", split="train", seed=0)
for _ in range(3):
    obs, info = env.reset()
    print(f"pendulum reset: env_id {info['env_id']:3d}  params {info['params']}")

# %% [markdown]
# The pendulum is gymnasium's `Pendulum-v1` with its mass $m$ and length $l$ changed. It
# observes $[\cos\theta, \sin\theta, \dot\theta]$ ($\theta = 0$ is upright) and is rewarded for
# swinging up and balancing. As a uniform rod it obeys
#
# $$\ddot\theta = \frac{3g}{2l}\sin\theta + \frac{3}{m l^2}\,u .$$
#
# ## The same actions under different physics
#
# `replay_actions` replays one action sequence from the same start state in a pinned setting.
# Any difference between the curves of {numref}`fig-pendulum-physics` comes from the physics.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The same actions under different physics. Left: the pendulum swings freely from the same start with three lengths. Right: the same short push moves pendulums of three masses.", "name": "fig-pendulum-physics"}, "image": {"alt": "Two line plots of the pendulum's angle from the bottom against time over six seconds. Left, no torque: the pendulum of length 0.5 oscillates fastest and the one of length 1.5 slowest. Right, the same push: the pendulum of mass 0.5 swings furthest and the one of mass 1.5 least."}}
pendulum = make("pendulum")
steps = 120
seconds = np.arange(steps + 1) * PENDULUM_DT
free = np.zeros((steps, 1), np.float32)
push = np.zeros((steps, 1), np.float32)
push[:15] = 2.0  # a full-torque push, then let go

# Lengths in blues, masses in oranges: the panels vary different parameters.
fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), layout="constrained")
free_angles, push_angles = {}, {}
for length, colour in zip((0.5, 1.0, 1.5), plt.cm.Blues([0.45, 0.7, 0.95]), strict=True):
    obs = replay_actions(pendulum, free, seed=1, params={"mass": 1.0, "length": length})
    free_angles[length] = angle_from_bottom(obs)
    axes[0].plot(seconds, free_angles[length], color=colour, label=f"l = {length} (left)")
for mass, colour in zip((0.5, 1.0, 1.5), plt.cm.Oranges([0.45, 0.7, 0.95]), strict=True):
    obs = replay_actions(pendulum, push, seed=1, params={"mass": mass, "length": 1.0})
    push_angles[mass] = angle_from_bottom(obs)
    axes[1].plot(seconds, push_angles[mass], color=colour, label=f"m = {mass} (right)")
axes[0].set(title="no torque, m = 1: length sets the period", xlabel="time (s)")
axes[1].set(title="same push, l = 1: mass sets the response", xlabel="time (s)")
for ax in axes:
    ax.set_ylabel("angle from the bottom (rad)")
fig.legend(loc="outside lower center", ncols=6, fontsize=8)
plt.show()

# %% tags=["remove-cell"]
# The caption's and titles' claims: a longer pendulum swings more slowly (fewer sign changes in
# the same time); the same push moves a lighter pendulum further.
half_periods = {length: len(sign_changes(a)) for length, a in free_angles.items()}
assert half_periods[0.5] > half_periods[1.0] > half_periods[1.5], half_periods
peaks = [np.abs(push_angles[m]).max() for m in (0.5, 1.0, 1.5)]
assert peaks[0] > peaks[1] > peaks[2], peaks

# %% [markdown]
# The MuJoCo {cite:p}`todorov2012mujoco` families behave the same way, in more dimensions. In
# {numref}`fig-cheetah-gait` one open-loop gait drives HalfCheetah with all its body masses
# scaled. Its forward velocity and the distance it covers soon differ.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "HalfCheetah driven by one open-loop gait (the back leg's joints follow a 1.5 Hz sine, the front leg's the opposite phase), with all body masses scaled by 0.5, 1 and 1.5. Left: forward velocity; right: distance covered.", "name": "fig-cheetah-gait"}, "image": {"alt": "Two line plots against time for three mass scales. Left: the forward velocity oscillates differently for each mass. Right: the distance covered by the three cheetahs drifts apart, ending at three different values."}}
cheetah = make("halfcheetah")
cheetah_time = np.arange(CHEETAH_STEPS) * 0.05
wave = np.sin(2 * np.pi * 1.5 * cheetah_time)[:, None]
gait = np.concatenate([np.repeat(wave, 3, 1), np.repeat(-wave, 3, 1)], 1).astype(np.float32)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
distance = {}
for mass, colour in zip((0.5, 1.0, 1.5), plt.cm.Oranges([0.45, 0.7, 0.95]), strict=True):
    obs = replay_actions(cheetah, gait, seed=0, params={"mass": mass, "damping": 1.0})
    velocity = obs[1:, 8]  # qvel[0], the forward velocity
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
# A single model trained on all these curves, without knowing which setting produced which,
# would blur them together. That is the problem RIA addresses.
#
# ## Train and test settings, and why the test is out of distribution
#
# The pendulum trains on the grid $m, l \in \{0.75, 0.80, \dots, 1.25\}$ (121 settings). Its
# test settings come in four groups that pair extremes: light with long, heavy with short. Every
# test value lies outside the train range (left of {numref}`fig-pendulum-settings`).
#
# But the dynamics feel only two coefficients: the free-swing frequency
# $\omega = \sqrt{3g/(2l)}$ and the torque gain $b = 3/(m l^2)$. `torque_gain` measures $b$ from
# the environment itself, and the right panel places each setting by the two.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The pendulum's train settings (black dots) and its four test groups (crosses). Left: by mass and length, as the settings are listed. Right: by free-swing frequency and torque gain, as the dynamics see them (log scales).", "name": "fig-pendulum-settings"}, "image": {"alt": "Two scatter plots. Left, mass against length from 0 to 2: the train settings form a dense square grid in the middle, and the test crosses lie in two corners outside it, light with long and heavy with short. Right, log-log, frequency against torque gain: test groups 0 and 1 lie left of the train cloud within its range of gain; groups 2 and 3 lie right of it, and group 3 also above it."}}
spec = get_family("pendulum")
train, test = spec.settings("train"), spec.settings("test")
groups = dict(enumerate(spec.test_groups))
train_gain = [torque_gain(pendulum, s) for s in train]
train_freq = [free_swing_frequency(s) for s in train]
test_gain = {g: [torque_gain(pendulum, test[i]) for i in grp] for g, grp in groups.items()}
test_freq = {g: [free_swing_frequency(test[i]) for i in grp] for g, grp in groups.items()}
gain_factor = max(test_gain[3]) / max(train_gain)

print(f"train: b in [{min(train_gain):.2f}, {max(train_gain):.2f}]")
print(f"train: free-swing frequency in [{min(train_freq):.2f}, {max(train_freq):.2f}] rad/s")
for g in groups:
    print(
        f"test group {g}: b in [{min(test_gain[g]):.2f}, {max(test_gain[g]):.2f}], "
        f"frequency in [{min(test_freq[g]):.2f}, {max(test_freq[g]):.2f}] rad/s"
    )
print(f"largest torque gain of group 3 / largest of the train settings: {gain_factor:.1f}")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
axes[0].scatter(
    [s["mass"] for s in train], [s["length"] for s in train], s=12, c="k", label="train"
)
axes[1].scatter(train_freq, train_gain, s=12, c="k", label="train")
for g, grp in groups.items():
    axes[0].scatter(
        [test[i]["mass"] for i in grp], [test[i]["length"] for i in grp], s=45, marker="x"
    )
    axes[1].scatter(test_freq[g], test_gain[g], s=45, marker="x", label=f"test group {g}")
axes[0].set(xlabel="mass m", ylabel="length l", xlim=(0, 2), ylim=(0, 2), title="as listed")
axes[0].set_aspect("equal")
axes[1].set(xscale="log", yscale="log", title="as the dynamics see them")
axes[1].minorticks_off()
axes[1].set_xticks([3, 4, 5, 6, 8], labels=["3", "4", "5", "6", "8"])
axes[1].set_yticks([2, 5, 10, 20, 40], labels=["2", "5", "10", "20", "40"])
axes[1].set(xlabel="free-swing frequency (rad/s)", ylabel="torque gain 3/(m l^2)")
axes[1].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% tags=["remove-cell"]
# The paragraphs around the figure, checked on the settings (they do not depend on the scale).
low_m, high_m = min(s["mass"] for s in train), max(s["mass"] for s in train)
low_l, high_l = min(s["length"] for s in train), max(s["length"] for s in train)
for s in test:
    assert not low_m <= s["mass"] <= high_m and not low_l <= s["length"] <= high_l, s
# Groups 0 and 1 are the light (and long) ones: the 8 test settings lighter than every train one.
assert sum(s["mass"] < low_m for s in test) == 8
for g in (0, 1):
    assert all(test[i]["mass"] < low_m and test[i]["length"] > high_l for i in groups[g]), g
    assert min(train_gain) <= min(test_gain[g]) and max(test_gain[g]) <= max(train_gain), g
    assert max(test_freq[g]) < min(train_freq), g
for g in (2, 3):
    assert all(test[i]["mass"] > high_m and test[i]["length"] < low_l for i in groups[g]), g
    assert min(test_freq[g]) > max(train_freq), g
assert any(b <= max(train_gain) for b in test_gain[2])  # group 2: partly inside
assert any(b > max(train_gain) for b in test_gain[2])
assert min(test_gain[3]) > max(train_gain)
assert 6.5 < gain_factor < 6.7, gain_factor
# Group 3: heavier than every train setting, yet a smaller m l^2 than any, and its largest gain
# is m = 1.6, l = 0.2's 46.9.
_inertia = [s["mass"] * s["length"] ** 2 for s in train]
for i in groups[3]:
    assert test[i]["mass"] * test[i]["length"] ** 2 < min(_inertia)
_top = max(groups[3], key=lambda i: torque_gain(pendulum, test[i]))
assert test[_top] == {"mass": 1.6, "length": 0.2}, test[_top]
assert abs(max(test_gain[3]) - 46.9) < 0.05, test_gain[3]

# %% [markdown]
# Out of distribution does not mean "new in every respect":
#
# - **Groups 0 and 1** (light and long): mass and length cancel in $b$, which lies *inside* the
#   train range; but they swing more slowly than any train pendulum.
# - **Groups 2 and 3** (heavy and short) swing faster than any train pendulum.
# - **Group 3** also reacts to torque more strongly than any train setting, up to 6.6 times:
#   its short arm outweighs its mass in $m l^2$. The largest gain, 46.9, is $m = 1.6$, $l = 0.2$'s.
#
# So every test setting leaves the train range in at least one coefficient. A model that has
# memorised the train settings is wrong on all of them.
#
# :::{admonition} The paper's test lists and the authors' code
# :class: dropdown
# The paper's table lists only the test *values* of each parameter (e.g. pendulum masses
# $\{0.2, 0.4, 0.5, 0.7, 1.3, 1.5, 1.6, 1.8\}$ and the same lengths). This could be read as all
# 64 combinations. The authors' code pairs them into the four groups drawn above, and `ria_core`
# follows the code. The paper's lists are kept in `ria_core.envs.settings.TEST_SETS_PAPER`. The
# other families' settings are listed the same way: `get_family(name).settings("test")` and
# `.test_groups`.
# :::
#
# ## Exercises
#
# **Exercise 1.** Measure the free-swing period $T$ of the pendulum with $m = 1$, $l = 1.8$ (a
# test length). Use `replay_actions(pendulum, free, seed=1, params=...)` and `angle_from_bottom`,
# as in {numref}`fig-pendulum-physics`. The angle changes sign twice per period; `sign_changes`
# gives the steps where it does, and a step lasts `PENDULUM_DT` seconds. Store $T$ in
# `answer_1` (a float, in seconds), and compare it with $2\pi / \omega$.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    obs = replay_actions(pendulum, free, seed=1, params={"mass": 1.0, "length": 1.8})
    changes = sign_changes(angle_from_bottom(obs))
    answer_1 = 2 * np.mean(np.diff(changes)) * PENDULUM_DT

# %%
check_form("answer_1", answer_1, kind=float, low=0, hint="a period in seconds")

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_1 = 2 * np.pi / free_swing_frequency({"mass": 1.0, "length": 1.8})
check("answer_1", answer_1, expected_1, tol=0.1, hint="two sign changes per period; steps times dt")

# %% [markdown]
# **Exercise 2.** Compute the torque gain $b = 3/(m l^2)$ of every pendulum *test* setting from
# the formula. What share of them lies inside the range of the *train* settings' gains, from the
# smallest to the largest? Store the share in `answer_2` (a float between 0 and 1). It tells you
# how often "out of distribution in $m$ and $l$" is *not* out of distribution in $b$.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    gain = lambda s: 3 / (s["mass"] * s["length"] ** 2)  # noqa: E731
    low, high = min(map(gain, train)), max(map(gain, train))
    answer_2 = float(np.mean([low <= gain(s) <= high for s in test]))

# %%
check_form("answer_2", answer_2, kind=float, low=0, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_2 = np.mean([min(train_gain) <= b <= max(train_gain) for b in sum(test_gain.values(), [])])
check(
    "answer_2",
    answer_2,
    expected_2,
    tol=1e-6,
    hint="count the test gains within [min, max] of the train gains",
)

# %% [markdown]
# **Exercise 3.** In *Cripple HalfCheetah*, one of the six joints (0 `bthigh`, 1 `bshin`,
# 2 `bfoot`, 3 `fthigh`, 4 `fshin`, 5 `ffoot`) ignores its action. The environment below hides
# which one. Find it by interaction only: `probe(j)` returns the observation after one step
# that moves only joint `j` (`probe(None)` moves none), always from the same start. Store the
# joint's index in `answer_3` (an int). This is, in miniature, what a context encoder must do:
# infer the hidden $Z$ from how the system reacts.

# %%
mystery = make("cripple_halfcheetah", split="test", seed=7)
_, hidden_info = mystery.reset()  # the answer is in hidden_info: do not look
probe = lambda joint: observe_after(mystery, hidden_info["params"], joint)  # noqa: E731

answer_3 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    still = probe(None)
    effect = [np.abs(probe(j) - still).max() for j in range(6)]
    answer_3 = int(np.argmin(effect))  # the joint whose torque changes the observation least
    print("largest change of the observation per joint:", np.round(effect, 4))

# %%
check_form("answer_3", answer_3, kind=int, low=0, high=5)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_3 = hidden_info["params"]["crippled_joint"]
check(
    "answer_3",
    answer_3,
    expected_3,
    hint="the crippled joint's torque changes the observation least",
)

# %% [markdown]
# **Question 1 (interpretation).** Test groups 0 and 1 have torque gains inside the train range.
# Would a model that fits every train setting well predict how a group-0 pendulum swings
# freely? What would it get wrong, and why? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# No. A group-0 pendulum is long, so its free-swing frequency lies below that of every train
# pendulum (the printout above: the group's largest frequency is below the train's smallest).
# The torque gain is familiar, but the model must extrapolate in $\omega$; it will likely predict
# a swing that is too fast. A context that encodes only "looks like a train setting" cannot help.
#
# *Grading guide:* full credit names the free-swing frequency (or the length through
# $\sqrt{3g/2l}$) as the coefficient outside the train range, and says that the model must
# extrapolate in it, although $b$ is in range.
# :::

# %% [markdown]
# ## Summary
#
# - Dynamics generalization: the transition depends on hidden factors $Z$ that change between
#   episodes. Train on some values of $Z$; act well on unseen ones.
# - `make(name, split, seed)` builds one of six families; `info["params"]` says which setting a
#   reset drew, for evaluation only.
# - The pendulum's dynamics feel two coefficients, and every test setting leaves the train range
#   in at least one of them.
# - The hidden $Z$ shows in how the system responds to actions. The context encoder of the next
#   chapters learns to read it without labels.
