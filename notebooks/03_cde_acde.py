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
# # The intervention in practice: CDE and ACDE
#
# RIA compares two contexts $\hat z^i$ and $\hat z^j$ by their *direct effect* on the next
# state: how much the model's prediction moves when one context is swapped for the other.
# This chapter computes that effect (the {term}`CDE`, eqs. 3-4) and its batch average (the
# {term}`ACDE`, eq. 5) with `acde`: first on toy models with a closed form, then on a trained
# RIA model. It ends with the similarities $w$ of eq. 6, which the relation loss of the next
# chapter uses.

# %% tags=["hide-input"]
# %matplotlib inline
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import Markdown, display

from ria_core import (
    Config,
    LinearToy,
    SegmentSampler,
    TransitionSCM,
    acde,
    analysis_settings,
    block_means,
    cached_run,
    cde_closed_form,
    chapter_card,
    check,
    check_form,
    current_scale,
    distance_rank_correlation,
    get_family,
    load_losses,
    load_results,
    pair_auroc,
    pair_masks,
    plot_acde_blocks,
    plot_distance_to_similarity,
    plot_state_effect,
    read_config,
    run_dir_for,
    similarity_weights,
    solutions_enabled,
)

SCALE = current_scale()
rng = np.random.default_rng(0)
torch.manual_seed(0)
print("scale:", SCALE)

# %% tags=["remove-input"]
chapter_card("03_cde_acde")

# %% [markdown]
# **Core:** the definition of the ACDE, the two toys and the similarity $w$ (about 20
# minutes). The trained model's ACDE matrix and the stored runs' AUROC can wait for a second
# reading. How the $B \times B$ matrix is computed fast, what it costs, and how accurate a
# subset of the states is, are in the research record ({doc}`r8_method_engineering`).
#
# **You need** chapter 2 (the causal graph, eqs. 3-5 and why the do-operators can be
# dropped), the structure of the model $\hat f(s, a, \hat z)$ (an ensemble of MLPs that
# predict the next state from the state, the action and a context $\hat z$,
# {cite:p}`chua2018deep`), and basic PyTorch.

# %% [markdown]
# ## From one direct effect to a distance between contexts
#
# Chapter 2 defined the direct effect of switching the environment factor from $\hat z^i$ to
# $\hat z^j$ at a state $s_t$ and an action $a_t$, and showed why, without a hidden confounder,
# it can be read off a dynamics model fitted to observational data:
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
# With a model, eq. 4 is a difference of two predictions,
# $\mu(s_t, a_t, \hat z^i) - \mu(s_t, a_t, \hat z^j)$, where $\mu$ is the model's predicted
# mean. The effect depends on the state, so the paper {cite:p}`guo2022relational` averages its
# size over the states and actions of the mini-batch, $n_{\mathrm{acde}}$ of them (the paper's
# $N$, all of the batch):
#
# $$
# \mathrm{ACDE}_{\hat z^i, \hat z^j}
#   = \frac{1}{n_{\mathrm{acde}}} \sum_{n=1}^{n_{\mathrm{acde}}}
#     \left| \mathrm{CDE}_{\hat z^i, \hat z^j}(s_t^n, a_t^n) \right|.
# \tag{5}
# $$
#
# The next state is a vector, and eq. 5 does not say how $|\cdot|$ treats it. `ria_core` takes
# the mean absolute value over the state dimensions (an L1 distance divided by the dimension
# $D_s$), measured in the model's *normalised* output space, where every dimension has unit
# variance over the data. So for $n_{\mathrm{acde}}$ states and $B$ contexts,
#
# $$
# d^{i,j} = \frac{1}{n_{\mathrm{acde}}} \sum_{n=1}^{n_{\mathrm{acde}}} \frac{1}{D_s}
#   \sum_{c=1}^{D_s} \big|\mu_c(s^n, a^n, \hat z^i) - \mu_c(s^n, a^n, \hat z^j)\big| ,
# $$
#
# a $B \times B$ matrix, symmetric, with a zero diagonal. `acde(mean_fn, obs, act, z)` computes
# it for any function `mean_fn(obs [R, D_s], act [R, D_a], z [R, D_z]) -> [R, D_s]` that
# predicts the mean next state of $R$ rows.
#
# For a trained model, $d$ is in standard deviations of the one-step state change: $d = 0.1$
# means that swapping the contexts moves the predicted next state by a tenth of a typical
# one-step change. The toys below are in the state's own units.
#
# :::{admonition} The unit of $d$
# :class: dropdown
# A trained model's $\mu$ predicts the *normalised* state change,
# $(s_{t+1, c} - s_{t, c} - m_c) / \sigma_c$ for each dimension $c$, where $m_c$ and $\sigma_c$
# are the mean and the standard deviation of that dimension's one-step change over the
# training data (the model's target normaliser). The state is the same on both sides of a CDE,
# so the difference of two normalised predictions is the difference of the two predicted next
# states divided by $\sigma_c$: $d^{i,j}$ is the mean *absolute* (not squared) difference
# between the next states that the two contexts predict, in standard deviations of a one-step
# change, averaged over states and dimensions. $d = 0.1$ means that swapping the contexts moves
# the predicted next state by a tenth of a typical one-step change. The toys below, and
# chapter 2's SCM, predict the next state directly, so there $d$ is in the state's own units.
# :::


# %% [markdown]
# ## A toy with a closed form: a model linear in $z$
#
# Let the mean be linear in everything, $\mu(s, a, z) = A s + B a + C z$ (`LinearToy`). Then
# the CDE is $C(z^i - z^j)$ at *every* state: the states and actions cancel. So the ACDE is
# $\frac{1}{D_s}\sum_c |[C(z^i - z^j)]_c|$, whatever states we average over. We check that
# `acde` returns exactly this.

# %%
DS, DA, DZ = 3, 1, 2  # pendulum-sized state and action, a 2-d context
toy = LinearToy.random(DS, DA, DZ)
C_toy = toy.C
linear_mean_fn = toy.mean_fn
obs_toy = torch.randn(64, DS, dtype=torch.float64)
act_toy = torch.randn(64, DA, dtype=torch.float64)
z_toy = torch.randn(6, DZ, dtype=torch.float64)
d_toy = acde(linear_mean_fn, obs_toy, act_toy, z_toy)
closed = toy.closed_form_acde(z_toy)  # [B, B] mean_c |C (z_i - z_j)|_c
print(f"largest |acde - closed form|: {(d_toy - closed).abs().max():.2e}")
other_states = acde(linear_mean_fn, 5 + 3 * obs_toy, act_toy, z_toy)
print(f"same contexts, very different states: change {(other_states - d_toy).abs().max():.2e}")

# %% tags=["remove-cell"]
assert (d_toy - closed).abs().max() < 1e-12
assert (other_states - d_toy).abs().max() < 1e-12


# %% [markdown]
# Both differences are at the level of floating-point rounding. For a linear model the
# averaging over states is idle. It matters as soon as the effect of $z$ depends on the state.
#
# **Exercise 1.** For the linear toy, compute the ACDE between the contexts $z^i = (1, 0)$ and
# $z^j = (0, 1)$ from the matrix `C_toy` alone (no call to `acde`). Store it in `answer_1`,
# a float.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # The CDE is C (z_i - z_j) at every state; eq. 5 then takes the mean absolute value over dims.
    answer_1 = float((C_toy[:, 0] - C_toy[:, 1]).abs().mean())

# %%
check_form("answer_1", answer_1, kind=float, low=0.0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
pair = torch.tensor([[1.0, 0.0], [0.0, 1.0]], dtype=torch.float64)
expected_1 = float(acde(linear_mean_fn, obs_toy, act_toy, pair)[0, 1])
check("answer_1", answer_1, expected_1, hint="the CDE is C (z_i - z_j): abs, then mean")

# %% [markdown]
# ## A toy where the state matters
#
# The structural causal model of chapter 2, `TransitionSCM`, has the mechanism
# $\mathbb{E}[S_{t+1} \mid s, a, z] = b_s s + b_a a + b_z z + b_{sz} s z$. Its CDE is
# $(b_z + b_{sz} s)(z^i - z^j)$: its size grows with $s$, and it *changes sign* at
# $s^* = -b_z / b_{sz}$. We lower $b_z$ so that $s^*$ lies inside the data, and hand the true
# mechanism to `acde` (`scm.as_mean_fn()`), with states sampled from the SCM itself. The exact
# ACDE is the average of $|$`cde_closed_form`$|$ over the same states.

# %%
LEVELS = (-1.0, -0.5, 0.5, 1.0)  # four environments
scm = TransitionSCM(z_levels=LEVELS, next_z=0.2, next_sz=0.6)
data = scm.sample(2000, rng)
s_obs = torch.tensor(data["S"][:, None])
a_obs = torch.tensor(data["A"][:, None])
z_lv = torch.tensor(LEVELS, dtype=torch.float64)[:, None]
d_scm = acde(scm.as_mean_fn(), s_obs, a_obs, z_lv)
exact = np.array(
    [
        [np.abs(cde_closed_form(scm, data["S"], data["A"], zi, zj)).mean() for zj in LEVELS]
        for zi in LEVELS
    ]
)
print(f"largest |acde - exact| over the 4 x 4 matrix: {np.abs(d_scm.numpy() - exact).max():.2e}")
s_star = -scm.next_z / scm.next_sz
cde_pair = cde_closed_form(scm, data["S"], data["A"], 1.0, -1.0)
print(f"sign change of the CDE at s* = {s_star:.3f}")
print(f"share of states below s*: {np.mean(data['S'] < s_star):.2f}")
print(f"z = +1 vs z = -1: ACDE = mean |CDE| = {d_scm[3, 0]:.3f}")
print(f"                  |mean CDE|       = {abs(cde_pair.mean()):.3f}")

# %% tags=["remove-cell"]
assert np.abs(d_scm.numpy() - exact).max() < 1e-12
# The signed average understates the effect: states on both sides of s* cancel.
assert 0.1 < np.mean(data["S"] < s_star) < 0.9
assert abs(cde_pair.mean()) < 0.6 * float(d_scm[3, 0])

# %% [markdown]
# Averaging the signed CDE would let the states on both sides of $s^*$ cancel, and
# understate how differently the two environments move; eq. 5 averages the absolute value.
#
# The ACDE also depends on *which* states are averaged over. Below, the same pair of contexts
# ($z^i = 1$, $z^j = -1$) is compared on the states visited by each environment separately:
# the states of the environment $z = -1$ lie nearer the sign change, where the two contexts
# act alike, than those of $z = +1$, so the same pair is closer on them (a smaller ACDE, not a
# small one). This is why the paper takes the states from the data
# (the mini-batch) and not from an arbitrary distribution: the distance is measured where the
# model will be used and where it was trained.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The SCM toy. Left: the CDE of z = +1 against z = -1 as a function of the state s. Right: the states each of the two environments visits. A dotted line marks s*, where the effect changes sign.", "name": "fig-state-effect"}, "image": {"alt": "Left panel: a straight line of the direct effect against the state, crossing zero at a dotted vertical line s-star. Right panel: two histograms of the states visited by the environments z = -1 and z = +1, with the same dotted line; the states of z = -1 lie nearer s-star."}}
grid = np.linspace(data["S"].min(), data["S"].max(), 200)
acde_by_env, states_by_env = {}, {}
for z in (-1.0, 1.0):
    mask = data["Z"] == z
    d_env = acde(scm.as_mean_fn(), s_obs[mask], a_obs[mask], z_lv)
    acde_by_env[z] = float(d_env[3, 0])  # the pair z = +1, z = -1 on this environment's states
    states_by_env[f"states of z = {z:+.0f}: ACDE(+1, -1) = {acde_by_env[z]:.2f}"] = data["S"][mask]
fig = plot_state_effect(grid, cde_closed_form(scm, grid, 0.0, 1.0, -1.0), states_by_env, s_star)
fig.axes[0].set_title("CDE(s) of z = +1 vs z = -1", fontsize=10)
plt.show()
print(f"ACDE(+1, -1) on the states of z = -1: {acde_by_env[-1.0]:.3f}")
print(f"ACDE(+1, -1) on the states of z = +1: {acde_by_env[1.0]:.3f}")

# %% tags=["remove-cell"]
# z = -1 lives nearer the sign change than z = +1, and the pair acts more alike on its states.
near_star = {z: abs(np.mean(data["S"][data["Z"] == z]) - s_star) for z in (-1.0, 1.0)}
assert near_star[-1.0] < near_star[1.0], near_star
assert acde_by_env[-1.0] < 0.8 * acde_by_env[1.0], acde_by_env


# %% [markdown]
# **Exercise 2.** For the SCM toy, which single state $s$ makes the environments $z = 0.5$ and
# $z = -0.5$ indistinguishable by their direct effect? Use the fields `scm.next_z` and
# `scm.next_sz`, and store the state in `answer_2`, a float. Then compute the ACDE between the
# two contexts on states close to it (e.g. `s_obs` within 0.05 of it): how small is it?

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # CDE(s) = (next_z + next_sz * s) (z_i - z_j) vanishes at s = -next_z / next_sz, for any pair.
    answer_2 = -scm.next_z / scm.next_sz
    near = (s_obs[:, 0] - answer_2).abs() < 0.05
    d_near = acde(scm.as_mean_fn(), s_obs[near], a_obs[near], z_lv)
    print(f"ACDE(+0.5, -0.5) on {int(near.sum())} states near s*: {d_near[2, 1]:.4f}")

# %%
check_form("answer_2", answer_2, kind=float)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
check(
    "answer_2",
    answer_2,
    predicate=lambda s: abs(cde_closed_form(scm, s, 0.0, 0.5, -0.5)) < 1e-9,
    hint="the CDE at this state is not 0: where does next_z + next_sz * s vanish?",
)

# %% [markdown]
# ## The ACDE of a trained RIA model
#
# Now the real thing: a RIA model trained on pendulum data at this book's scale (shared with
# the other chapters through `cached_run`). We draw one mini-batch the way the trainer does
# (`SegmentSampler`: $n_{\mathrm{seg}}$ = `segments_per_trajectory` random time steps from
# each of several trajectories), encode each sample's history window into $\hat z$, and
# compute the ACDE between all pairs of contexts, averaged over all the batch's own states and
# actions (eq. 5 with $n_{\mathrm{acde}} = B$).
#
# `model.mean_fn` is the ensemble's mean prediction (averaged over members) in the normalised
# target space. To make structure visible we sort the samples by environment, here by the
# pendulum's torque gain $b = 3 / (m l^2)$ (chapter 1), and by trajectory within it.

# %%
cfg = Config.for_scale(method="ria")
t0 = time.perf_counter()
result, _ = cached_run(cfg, evaluate=False, progress=False)
print(f"trained model ready in {time.perf_counter() - t0:.1f} s")
model, dataset = result.model, result.dataset
print(
    f"{dataset.n_trajectories} training trajectories, {len(dataset)} transitions, "
    f"{len({t.env_id for t in dataset.trajectories})} distinct settings"
)

sampler = SegmentSampler(dataset, cfg.batch_size, cfg.segments_per_trajectory, rng)
index = sampler.sample_index()
params = [dataset.trajectories[i].params for i in dataset.flat["traj"][index]]
gain = np.array([3 / (p["mass"] * p["length"] ** 2) for p in params])
order = np.lexsort((dataset.flat["traj"][index], gain))  # by gain, then by trajectory
batch = dataset.batch(index[order])
log_params = np.log([[p["mass"], p["length"]] for p in params])[order]
with torch.no_grad():
    z = model.encode(batch.history)
    d = acde(model.mean_fn, batch.obs, batch.act, z)
d_np = d.numpy()
n_b = len(index)
off = ~np.eye(n_b, dtype=bool)
# The three kinds of pairs: one trajectory, one setting but two trajectories, two settings.
masks = pair_masks(batch.traj.numpy(), batch.env_id.numpy())
same_traj_pairs = masks["same trajectory"]
shared_pairs = masks["same setting, other trajectory"]
diff_env_pairs = masks["different settings"]
print(f"batch: B = {n_b} samples from {len(np.unique(batch.traj))} trajectories")
env_of_traj = {int(t): int(e) for t, e in zip(batch.traj, batch.env_id, strict=True)}
envs = list(env_of_traj.values())
n_shared = sum(envs[i] == envs[j] for i in range(len(envs)) for j in range(i + 1, len(envs)))
print(f"pairs of trajectories that share a setting: {n_shared}")
print("pairs: " + "; ".join(f"{kind}: {mask.sum()}" for kind, mask in masks.items()))

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The ACDE matrix of one training batch of the trained RIA model, samples sorted by torque gain and trajectory (left), and the mean ACDE of each pair of trajectories against the distance of their true settings (right; distance 0 is the mean within each trajectory).", "name": "fig-acde-batch-matrix"}, "image": {"alt": "Left: a square heatmap of ACDE distances between the contexts of one batch, with white lines between trajectory blocks. Right: a scatter plot of the mean ACDE of each pair of trajectories against the distance between their true pendulum settings."}}
fig = plot_acde_blocks(d_np, batch.traj.numpy(), log_params, log=False)
fig.axes[0].set_xlabel("context $j$ (sorted by torque gain, then trajectory)")
fig.axes[1].set_xlabel(r"distance of the true settings, $\|\Delta \log(m, l)\|$")
ACDE_UNIT = "std. devs of the one-step state change"
fig.axes[1].set_ylabel(f"mean ACDE of the block ({ACDE_UNIT})")
fig.axes[2].set_ylabel(f"ACDE $d$ ({ACDE_UNIT})")  # the heatmap's colour bar
plt.show()

within = d_np[same_traj_pairs].mean()
between = d_np[~same_traj_pairs & off].mean()
print(f"mean ACDE within a trajectory {within:.4f}, between trajectories {between:.4f}")
print(f"ratio between / within: {between / within:.2f}")
if shared_pairs.any():
    print(f"mean ACDE between two trajectories of one setting {d_np[shared_pairs].mean():.4f}")
    print(f"mean ACDE between different settings {d_np[diff_env_pairs].mean():.4f}")
d_auroc = pair_auroc(-d_np, same_traj_pairs)
print(f"trajectory AUROC of -d (same-trajectory pairs, this batch): {d_auroc:.3f}")
block_mean, block_traj = block_means(d_np, batch.traj.numpy())
first_row = [int(np.flatnonzero(batch.traj.numpy() == t)[0]) for t in block_traj]
rho = distance_rank_correlation(block_mean, log_params[first_row], log=False)
print(f"Spearman rank correlation of block ACDE with the settings' distance: {rho:.3f}")

# %% tags=["remove-cell"]
# The unit of d (the paragraph on it above): a difference of the model's normalised means is the
# difference of the predicted next states divided by the target normaliser's std.
with torch.no_grad():
    _o, _a = batch.obs[:16], batch.act[:16]
    _zi, _zj = z[:1].expand(16, -1), z[-1:].expand(16, -1)
    _mu_diff = model.mean_fn(_o, _a, _zi) - model.mean_fn(_o, _a, _zj)
    _next = [
        model.predict_next_obs(model.per_member(_o), model.per_member(_a), model.per_member(zz))
        for zz in (_zi, _zj)
    ]
    _next_diff = _next[0].mean(0) - _next[1].mean(0)
assert torch.allclose(_next_diff, _mu_diff * model.out_norm.std, atol=1e-4, rtol=1e-3)
assert len(fig.axes) == 3 and fig.axes[2].get_ylabel().startswith("ACDE")
# The paragraph below: closer within a trajectory than between, on average, and by pair.
assert between / within > 1.2, (between, within)
assert d_auroc > 0.55, d_auroc
# Repeats of a setting are rare in the training data.
assert len({t.env_id for t in dataset.trajectories}) >= 0.75 * dataset.n_trajectories

# %% [markdown]
# How to read the figure. If the encoder and the model had learned what the paper hopes, the
# matrix would be dark in the diagonal blocks: two windows of one trajectory have the same
# direct effect, which the {term}`dist loss` asks for. It would get brighter away from the
# diagonal, since neighbouring blocks have similar torque gains. The printout says how far
# that holds for *this* model: the ratio of the mean distance between trajectories to the one
# within; the distance between two trajectories of one setting, when the batch holds such a
# pair; the *trajectory AUROC* of $-d$, for telling same-trajectory pairs from the others on
# this batch (0.5 is chance, 1 perfect); and the rank correlation between a trajectory pair's
# ACDE and the distance between their true settings (right panel). At every scale this book
# is built at, the ratio is above 1 and the AUROC above chance; how far above changes with
# the scale. The paper reports no ACDE matrix to compare with.

# %% [markdown]
# ### Does one batch show the order eq. 6 needs?
#
# Eq. 6 (next chapter) needs one property of the ACDE: two trajectories of the *same* setting
# should be closer, by direct effect, than trajectories of different settings, so that they get
# a high similarity $w$ and are pulled together. The batch above is one sample of pairs, with
# few pairs of trajectories that share a setting, if any. What it shows:

# %%
if shared_pairs.any():
    d_shared, d_other = d_np[shared_pairs].mean(), d_np[diff_env_pairs].mean()
    verdict = "farther apart than" if d_shared > d_other else "closer than"
    text = (
        f"On this batch, the trajectories that share a setting are **{verdict}** trajectories of "
        f"different settings: mean ACDE {d_shared:.4f} against {d_other:.4f}."
    )
    if d_shared > d_other:
        text += " That is the opposite of what eq. 6 needs."
    else:
        text += " That is the order eq. 6 needs."
else:
    text = "This batch holds no two trajectories of one setting, so it cannot show the order."
display(Markdown(text))

# %% [markdown]
# One batch is an anecdote. To see how often the order is inverted we draw 50 more batches the
# same way (with their own random generator, so that the rest of the chapter sees the same
# batches as before) and, in each batch that holds two trajectories of one setting, compare the
# mean ACDE of those pairs with the mean ACDE of the pairs of different settings.

# %%
N_CHECK = 50
check_sampler = SegmentSampler(
    dataset, cfg.batch_size, cfg.segments_per_trajectory, np.random.default_rng(1)
)
n_comparable = n_inverted = 0
with torch.no_grad():
    for _ in range(N_CHECK):
        b = dataset.batch(check_sampler.sample_index())
        b_masks = pair_masks(b.traj.numpy(), b.env_id.numpy())
        b_shared, b_diff = b_masks["same setting, other trajectory"], b_masks["different settings"]
        if not b_shared.any():
            continue  # no two trajectories of one setting: nothing to compare
        d_b = acde(model.mean_fn, b.obs, b.act, model.encode(b.history)).numpy()
        n_comparable += 1
        n_inverted += int(d_b[b_shared].mean() > d_b[b_diff].mean())
n_settings = len({t.env_id for t in dataset.trajectories})
if n_comparable:
    text = (
        f"Of the {N_CHECK} batches, {n_comparable} hold two trajectories of one setting. In "
        f"**{n_inverted} of these {n_comparable}** ({n_inverted / n_comparable:.0%}) the "
        "trajectories of one setting are farther apart by ACDE than trajectories of different "
        "settings."
    )
else:
    text = (
        f"None of the {N_CHECK} batches holds two trajectories of one setting: at this scale "
        f"the {dataset.n_trajectories} training trajectories come from {n_settings} distinct "
        "settings, so there is nothing to compare."
    )
display(Markdown(text))

# %% [markdown]
# When can the order invert? When the ACDE separates settings only weakly. The analysis of
# chapter 7 measures that on many contexts, with another AUROC: the *setting AUROC* of $w$,
# for telling same-setting pairs from different-setting pairs (0.5 is chance, 1 a perfect
# separation). It is not the trajectory AUROC above, which asks about one batch's
# same-trajectory pairs. The stored study runs of `ria` under `results/` (the research record) give it for
# 3,000 gradient steps, with the paper's future segment ($M = 5$, `results/study`)
# and without it ($M = 1$, `results/study_m1`, each context predicting only its own
# next transition).

# %%
STORED = Path("..") / "results"
frames = []
for folder in ("study_m1", "study"):
    runs = load_results(STORED / folder)
    runs = runs[(runs["env"] == "pendulum") & (runs["method"] == "ria")]
    steps = load_losses(STORED / folder).groupby(["env", "method", "seed"])["steps"].sum()
    frames.append(
        runs.assign(
            **{
                "stored runs": f"results/{folder}",
                "M (future transitions)": [
                    read_config(run_dir_for(STORED / folder, "pendulum", "ria", seed)).future_length
                    for seed in runs["seed"]
                ],
                "gradient steps": [int(steps["pendulum", "ria", seed]) for seed in runs["seed"]],
                "w AUROC": runs["w_auroc"],
            }
        )
    )
stored_w = pd.concat(frames, ignore_index=True)
w_table = stored_w.groupby("stored runs").agg(
    **{
        "M (future transitions)": ("M (future transitions)", "max"),
        "gradient steps": ("gradient steps", "max"),
        "w AUROC, mean": ("w AUROC", "mean"),
        "w AUROC, std": ("w AUROC", lambda x: x.std(ddof=0)),
        "seeds": ("w AUROC", "count"),
    }
)
w_table.round(3)

# %% tags=["remove-cell"]
_m1, _m5 = w_table.loc["results/study_m1"], w_table.loc["results/study"]
assert _m1["M (future transitions)"] == 1 and _m5["M (future transitions)"] == 5, w_table
assert _m1["gradient steps"] == _m5["gradient steps"] == 3000, w_table
assert 0.7 < _m1["w AUROC, mean"] < _m5["w AUROC, mean"] < 0.9, w_table  # "0.75 to 0.8", "< 0.9"
assert _m5["w AUROC, mean"] - _m1["w AUROC, mean"] < 0.1, w_table  # "a little higher"


# %% [markdown]
# After 3,000 gradient steps the setting AUROC of $w$ is between 0.7 and 0.9 with or without
# the future segment, a little higher with it. So many same-setting pairs are still farther
# apart than many different-setting pairs, and a batch with one or two same-setting pairs can
# show the order inverted (the count above says how often this build's model does). Chapter 7
# computes the same statistic for this build's own model (book preset), on other contexts:
# two random-action episodes in each of five training settings and four test settings, where
# the study's runs use a grid of nine training settings and all sixteen test settings, five
# held-out episodes each. The statistic is the same; the models and the contexts differ, so
# the numbers are not expected to agree.

# %% tags=["remove-cell"]
# The paragraph above: chapter 7's contexts against the study's measurement.
_book, _study = Config.for_scale("book"), Config.for_scale("study")
assert _book.measurement == "legacy" and _study.measurement == "balanced"
assert _study.analysis_episodes == 5 and _study.analysis_grid == 3  # a 3 x 3 grid: nine
_chosen = analysis_settings("pendulum")  # the settings chapter 7 analyses
assert len(_chosen["train"]) == 5 and len(_chosen["test"]) == 4, _chosen
assert len(get_family("pendulum").settings("test")) == 16

# %% [markdown]
# ## From distance to similarity
#
# Eq. 6 (next chapter) needs a similarity $w \in (0, 1]$, large for contexts with similar
# direct effects. The paper maps $d$ through the {term}`similarity weight`
# $w^{i,j} = \exp(-d^{i,j} / \beta)$, with $\beta = 0.6$, after "normalising $d$ with the batch
# variance" so that one $\beta$ fits every task, whatever its state dimension and scale.
# `similarity_weights(d, beta)` divides by the standard deviation of all $B^2$ entries (dividing by
# the variance would not remove the scale), so
#
# $$
# w^{i,j} = \exp\!\Big(-\frac{d^{i,j}}{\beta\, \mathrm{std}(d)}\Big),
# $$
#
# unchanged if $d$ is multiplied by any constant. It is detached: $w$ is a target, and no
# gradient flows through it.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "From distance to similarity. Left: w = exp(-x / beta) against the normalised distance x = d / std(d), for several beta, with the batch pairs as points. Right: histograms of the trained model's w per kind of pair.", "name": "fig-similarity"}, "image": {"alt": "Left: decreasing exponential curves of the similarity w against the normalised distance, one per beta, with the batch pairs as points. Right: overlaid histograms of w for pairs of one trajectory, pairs of one setting from other trajectories, and pairs of different settings."}}
w = similarity_weights(d, beta=cfg.beta)
print(f"beta = {cfg.beta}; std(d) over the batch = {d.std(correction=0):.4f}")
w_scaled = similarity_weights(100 * d, beta=cfg.beta)
print(f"similarity of 100 d vs of d: largest difference {(w_scaled - w).abs().max():.2e}")
print(f"w at one standard deviation: exp(-1 / beta) = {np.exp(-1 / cfg.beta):.3f}")

w_np = w.numpy()
fig = plot_distance_to_similarity(d_np, w_np, cfg.beta, masks)
fig.axes[1].set_title("similarity of the trained model's contexts", fontsize=10)
plt.show()
mean_w = {kind: float(w_np[mask].mean()) for kind, mask in masks.items() if mask.any()}
for kind, value in mean_w.items():
    print(f"mean w, {kind + ':':32s} {value:.3f}  ({masks[kind].sum()} pairs)")
w_auroc = pair_auroc(w_np, same_traj_pairs)
print(f"trajectory AUROC of w (same-trajectory pairs, this batch): {w_auroc:.3f}")
other_traj_pairs = ~same_traj_pairs & off
w_by_beta = {}
for beta in (0.2, 0.6, 2.0):
    w_by_beta[beta] = float(similarity_weights(d, beta=beta).numpy()[other_traj_pairs].mean())
    print(f"beta = {beta}: mean w of different-trajectory pairs {w_by_beta[beta]:.3f}")

# %% tags=["remove-cell"]
assert (w_scaled - w).abs().max() < 1e-4
assert mean_w["same trajectory"] > mean_w["different settings"], mean_w
assert abs(w_auroc - d_auroc) < 1e-3, (w_auroc, d_auroc)  # float32 w can tie distinct d
assert w_by_beta[0.2] < w_by_beta[0.6] < w_by_beta[2.0], w_by_beta

# %% [markdown]
# In the right panel, the histogram of the pairs "same setting, other trajectory" (drawn only
# when the batch holds such pairs) is the case eq. 6 is built for: two trajectories of one
# setting should get a *higher* $w$ than trajectories of different settings, so that the
# relation loss pulls them together. Pairs of one trajectory get a higher mean $w$ than pairs
# of different settings at every scale this book is built at (the dist loss pulls them
# together). For the pairs eq. 6 is about, this batch shows:

# %%
if "same setting, other trajectory" in mean_w:
    w_shared, w_other = mean_w["same setting, other trajectory"], mean_w["different settings"]
    text = (
        f"The two trajectories of one setting get a mean $w$ of {w_shared:.3f}, "
        f"{'higher' if w_shared > w_other else 'lower'} than the {w_other:.3f} of the pairs of "
        "different settings: "
        + ("the order eq. 6 needs." if w_shared > w_other else "the opposite of what eq. 6 needs.")
    )
else:
    text = (
        "This batch holds no two trajectories of one setting, so the right panel has no "
        "histogram for them and the batch cannot show the order."
    )
display(Markdown(text))

# %% [markdown]
# A batch holds only as many such pairs as the printout of the heatmap section counts (often
# none or one pair of trajectories), so on one batch this is an anecdote, not a measurement
# (the subsection "Does one batch show the order eq. 6 needs?" above counts how often a batch
# shows the wrong order); the cluster-analysis chapter measures the separation of settings on
# many contexts.
#
# $w$ is a monotone function of $d$, so its trajectory AUROC equals that of $-d$ above: the mapping
# changes how *strongly* the relation loss treats a pair as positive, not which pairs look
# alike. $\beta$ sets that strength: with a small $\beta$ only near-identical contexts count
# as similar and eq. 6 approaches the plain relation loss of eq. 2 (all other pairs pushed
# apart); with a large $\beta$ the weights of all pairs move towards 1 and more of them are
# pulled together (the printout: the mean $w$ of pairs of different trajectories grows with
# $\beta$). Because $d$ is divided by its own spread, $w$ says how close a pair is *relative to
# the rest of the batch*: even a batch of identical environments gets some pairs with small
# $w$.

# %% [markdown]
# **Exercise 3.** Compute $w$ for the batch distance `d` with $\beta = 0.3$ directly from the
# formula above (population standard deviation over all $B^2$ entries). Store the `[B, B]`
# tensor in `answer_3`.

# %%
answer_3 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    answer_3 = torch.exp(-d / (0.3 * d.std(correction=0)))

# %%
check_form("answer_3", answer_3, shape=tuple(d.shape), low=0.0, high=1.0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_3 = similarity_weights(d, beta=0.3)
check(
    "answer_3",
    answer_3,
    expected_3,
    tol=1e-4,
    hint="the population std (correction=0) over all B^2 entries of d",
)

# %% [markdown]
# **Question 1 (interpretation).** This chapter printed a trajectory AUROC of $w$ (one batch,
# same-*trajectory* pairs); the stored study runs report a setting AUROC of $w$
# (same-*setting* pairs, many contexts). Which task would you expect to be easier, and why?
# Which of the two does eq. 6 need?
# Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# Two windows of one trajectory share everything that varies within an episode (its start
# state, its actions, its stretch of the state space), and the dist loss pulls exactly these
# pairs together, so they are close even when the context carries redundant information.
# Two trajectories of one setting share only the physics. Eq. 6 needs the second: the
# relation loss should pull together contexts of the same *setting* from different
# trajectories, and the stored runs' setting AUROC (between 0.7 and 0.9 after 3,000 steps)
# shows it is only partly there.
#
# *Grading:* full credit says what a trajectory shares beyond the setting (redundant,
# episode-specific information) and that eq. 6 needs the setting-level order.
# :::

# %% [markdown]
# ## Summary
#
# - The CDE of eq. 4 is a difference of two model predictions at one state and action. The
#   ACDE of eq. 5 averages its size over the mini-batch's states and, in `ria_core`, over the
#   (normalised) state dimensions. `acde(mean_fn, obs, act, z)` returns the $B \times B$
#   matrix.
# - For a model linear in $z$ the ACDE is $\mathrm{mean}|C(z^i - z^j)|$, whatever the states.
#   When the effect of $z$ depends on the state it can change sign, so the absolute value is
#   taken before averaging, and the states averaged over matter: the paper uses the data's
#   own.
# - Two AUROCs of $w$ answer two questions. The *trajectory* AUROC (one batch) asks whether
#   windows of one trajectory look alike; the *setting* AUROC (chapter 7, and the stored study
#   runs, 0.7 to 0.9 after 3,000 steps) asks whether trajectories of one setting do. The
#   second is only partly achieved, so a batch can put two trajectories of one setting
#   farther apart than different settings.
# - `similarity_weights` turns distances into $w = \exp(-d / (\beta\,\mathrm{std}(d)))$, a
#   scale-free, detached target for eq. 6; $\beta$ sets how many pairs count as similar.
#
# ## References
#
# - {cite:t}`guo2022relational`: Section 3.4, eqs. 3-6.
# - {cite:t}`pearl2001direct`: the controlled direct effect.
# - {cite:t}`pearl2016causal`: averaging effects over a population of states.
# - {cite:t}`chua2018deep`: the ensemble model $\hat f$.
