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
# **You will learn**
#
# - how the controlled direct effect ({term}`CDE`, eqs. 3-4) and its batch average, the
#   {term}`ACDE` (eq. 5), are computed from a dynamics model with
# `ria_core.method.intervention.acde`;
# - what the ACDE is on toy models where it has a closed form, and why it must average the
#   *absolute* effect over the observed states;
# - what the ACDE matrix of a trained RIA model looks like on a mini-batch of pendulum data;
# - how the $B \times B$ matrix is computed in one vectorised call, why late injection of $z$
#   makes it cheap, and what it costs as the batch grows;
# - when one batch can show two trajectories of one setting *farther* apart than trajectories
#   of different settings, and how often the model of this build does;
# - how accurate the cheaper estimate from a subset of the states (`n_states`) is;
# - how distances become the similarities $w$ of eq. 6 (`similarity_weights`).
#
# **You need** chapter 2 (the causal graph, eqs. 3-5 and why the do-operators can be dropped),
# the structure of the model $\hat f(s, a, \hat z)$ (an ensemble of MLPs that predict the next
# state from the state, the action and a context $\hat z$, {cite:p}`chua2018deep`), and basic
# PyTorch.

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
    SegmentSampler,
    TransitionSCM,
    acde,
    block_means,
    cached_run,
    cde_closed_form,
    check,
    current_scale,
    distance_rank_correlation,
    load_losses,
    load_results,
    pair_auroc,
    pair_masks,
    pairwise_l1,
    plot_acde_blocks,
    plot_cost_curves,
    plot_distance_to_similarity,
    plot_state_effect,
    plot_subsample_errors,
    read_config,
    run_dir_for,
    similarity_weights,
    solutions_enabled,
)

SCALE = current_scale()
# Timing and Monte-Carlo sizes. Smoke only checks that every cell runs.
if SCALE == "smoke":
    TIMING_B = (4, 8, 16)  # batch sizes B (= n_acde) whose cost is measured
    LOOP_B = (4, 8)  # B at which the per-pair Python loop is timed too
    REPEATS = 2  # timing repetitions (the best is kept)
    N_DRAWS = 8  # random state subsets per n_states
else:
    TIMING_B = (8, 16, 32, 64, 128)
    LOOP_B = (8, 16)
    REPEATS = 3
    N_DRAWS = 12
rng = np.random.default_rng(0)
torch.manual_seed(0)
print("scale:", SCALE)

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
# **The unit of $d$.** A trained model's $\mu$ predicts the *normalised* state change,
# $(s_{t+1, c} - s_{t, c} - m_c) / \sigma_c$ for each dimension $c$, where $m_c$ and $\sigma_c$
# are the mean and the standard deviation of that dimension's one-step change over the
# training data (the model's target normaliser). The state is the same on both sides of a CDE,
# so the difference of two normalised predictions is the difference of the two predicted next
# states divided by $\sigma_c$: $d^{i,j}$ is the mean *absolute* (not squared) difference
# between the next states that the two contexts predict, in standard deviations of a one-step
# change, averaged over states and dimensions. $d = 0.1$ means that swapping the contexts moves
# the predicted next state by a tenth of a typical one-step change. The toys below, and
# chapter 2's SCM, predict the next state directly, so there $d$ is in the state's own units.

# %% [markdown]
# ## A toy with a closed form: a model linear in $z$
#
# Let the mean be linear in everything, $\mu(s, a, z) = A s + B a + C z$. Then the CDE is
# $C(z^i - z^j)$ at *every* state: the states and actions cancel, and the ACDE is
# $\frac{1}{D_s}\sum_c |[C(z^i - z^j)]_c|$, whatever states we average over. We check that
# `acde` returns exactly this.

# %%
DS, DA, DZ = 3, 1, 2  # pendulum-sized state and action, a 2-d context
A_toy = torch.randn(DS, DS, dtype=torch.float64)
B_toy = torch.randn(DS, DA, dtype=torch.float64)
C_toy = torch.randn(DS, DZ, dtype=torch.float64)


def linear_mean_fn(obs, act, z):
    """The toy model mu = A s + B a + C z, row by row: [R, D_s], [R, D_a], [R, D_z] -> [R, D_s]."""
    return obs @ A_toy.T + act @ B_toy.T + z @ C_toy.T


obs_toy = torch.randn(64, DS, dtype=torch.float64)
act_toy = torch.randn(64, DA, dtype=torch.float64)
z_toy = torch.randn(6, DZ, dtype=torch.float64)
d_toy = acde(linear_mean_fn, obs_toy, act_toy, z_toy)
diff = z_toy[:, None, :] - z_toy[None, :, :]  # [B, B, D_z] z_i - z_j
closed = (diff @ C_toy.T).abs().mean(dim=-1)  # [B, B] mean_c |C (z_i - z_j)|_c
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
# ## A toy where the state matters
#
# The structural causal model of chapter 2, `TransitionSCM`, has the mechanism
# $\mathbb{E}[S_{t+1} \mid s, a, z] = b_s s + b_a a + b_z z + b_{sz} s z$, so the CDE is
# $(b_z + b_{sz} s)(z^i - z^j)$: its size grows with $s$, and it *changes sign* at
# $s^* = -b_z / b_{sz}$. We lower $b_z$ so that $s^*$ lies inside the data, and hand the true
# mechanism to `acde` (`scm.as_mean_fn()`) with states sampled from the SCM itself. The exact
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

# %%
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
# ### Exercise 1: the linear toy by hand
#
# For the linear toy, compute the ACDE between the contexts $z^i = (1, 0)$ and $z^j = (0, 1)$
# from the matrix `C_toy` alone (no call to `acde`), and store it as a float in `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # The CDE is C (z_i - z_j) at every state; eq. 5 then takes the mean absolute value over dims.
    answer_1 = float((C_toy[:, 0] - C_toy[:, 1]).abs().mean())

# %%
pair = torch.tensor([[1.0, 0.0], [0.0, 1.0]], dtype=torch.float64)
expected_1 = float(acde(linear_mean_fn, obs_toy, act_toy, pair)[0, 1])
if check("answer_1", answer_1, expected_1, hint="the CDE is C (z_i - z_j): abs, then mean"):
    print(f"ACDE = {answer_1:.4f}")

# %% [markdown]
# ### Exercise 2: where two environments act alike
#
# For the SCM toy, which single state $s$ makes the environments $z = 0.5$ and $z = -0.5$
# indistinguishable by their direct effect? Use the fields `scm.next_z` and `scm.next_sz`,
# and store the state in `answer_2`. Then compute the ACDE between the two contexts on states
# drawn close to it (e.g. `s_obs` within 0.05 of it): how small is it?

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # CDE(s) = (next_z + next_sz * s) (z_i - z_j) vanishes at s = -next_z / next_sz, for any pair.
    answer_2 = -scm.next_z / scm.next_sz
    near = (s_obs[:, 0] - answer_2).abs() < 0.05
    d_near = acde(scm.as_mean_fn(), s_obs[near], a_obs[near], z_lv)
    print(f"ACDE(+0.5, -0.5) on {int(near.sum())} states near s*: {d_near[2, 1]:.4f}")

# %%
if check(
    "answer_2",
    answer_2,
    predicate=lambda s: abs(cde_closed_form(scm, s, 0.0, 0.5, -0.5)) < 1e-9,
    hint="the CDE at this state is not 0: where does next_z + next_sz * s vanish?",
):
    print(f"s* = {answer_2:.4f}")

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

# %%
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
print(f"AUROC of -d for same-trajectory pairs: {d_auroc:.3f}")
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
# How to read the figure. If the context encoder and the model had learned what the paper
# hopes, the matrix would be dark in the diagonal blocks (two windows of one trajectory have
# the same direct effect, which the {term}`dist loss` asks for) and would get brighter away from the
# diagonal, since neighbouring blocks have similar torque gains. The printout above says how
# far that holds for *this* model: the ratio of the mean distance between trajectories to the
# one within, the distance between two trajectories of one setting (when the batch happens to
# hold such a pair: the training data draw a setting per episode, so not every batch does;
# the count of 50 batches below says how many), the
# AUROC of $-d$ for telling same-trajectory pairs from the others (0.5 is chance, 1 is
# perfect), and the rank correlation between a trajectory pair's ACDE and the distance between
# their true settings (right panel). At every scale this book is built at, two windows of one
# trajectory are closer on average than two windows of different trajectories (the ratio is
# above 1) and the AUROC is above chance; how far above, and whether the block means follow
# the physics, changes with the scale, since the model, its training budget and the batch all
# come from it. The paper reports no ACDE matrix to compare with.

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
# chapter 7 measures that on many contexts: the AUROC of the similarity $w$ for telling
# same-environment pairs from different-environment pairs (0.5 is chance, 1 a perfect
# separation). The stored study runs of `ria` under `results/` (chapter 8) give it for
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
# After 3,000 gradient steps the AUROC of $w$ is between 0.7 and 0.9 with or without the
# future segment, a little higher with it: many same-setting pairs are still
# farther apart than many different-setting pairs, so a batch with one or two same-setting
# pairs can show the order inverted (the count above says how often this build's model does).
# This build's own model, trained at the book preset, is measured the same way in chapter 7.

# %% [markdown]
# ## How the $B \times B$ matrix is computed
#
# The ACDE needs the mean $\mu(s^n, a^n, \hat z^j)$ for every state $n$ and every context $j$:
# an $n_{\mathrm{acde}} \times B$ grid of predictions. `acde` builds the grid as one batch of
# $n_{\mathrm{acde}} \cdot B$ rows (row $n B + j$ holds state $n$ and context $j$), calls
# `mean_fn` **once**, reshapes the result to `[n_acde, B, D_s]` and hands it to `pairwise_l1`,
# which computes all $B^2$ distances with `torch.cdist(p=1)` per state. There is no Python loop
# over pairs, and gradients flow to $\hat z$ and to the model (the dist loss needs both).
#
# With *late injection* (the released RIA code, `z_injection="late"`) $\hat z$ only enters
# the last hidden layer, so there is a faster path, `model.pairwise_mean(obs, act, z)`:
# the first layers run on the $n_{\mathrm{acde}}$ states alone; the last hidden layer's
# pre-activation splits into a state part and a context part, $W_h h_n + W_z \hat z_j + b$,
# added by broadcasting; only the output layer runs on all $n_{\mathrm{acde}} \cdot B$ rows. It
# returns the means of every member, `[E, n_acde, B, D_s]`. Averaging over members *before*
# `pairwise_l1` gives exactly `acde` with `model.mean_fn`:

# %%
with torch.no_grad():
    grid_mu = model.pairwise_mean(batch.obs, batch.act, z)  # [E, n_acde, B, D_s]
    d_fast = pairwise_l1(grid_mu.mean(dim=0))
    d_members = pairwise_l1(grid_mu)  # [E, B, B], one ACDE matrix per member
print(f"pairwise_mean: {tuple(grid_mu.shape)} (members, states, contexts, state dims)")
print(f"largest |fast path - acde(mean_fn)|: {(d_fast - d).abs().max():.2e}")
ratio = (d_members.mean(0)[off] / d[off]).mean()
print(f"per-member ACDE, averaged over members, / ACDE of the ensemble mean: {ratio:.3f}")

# %% tags=["remove-cell"]
assert (d_fast - d).abs().max() < 1e-5 * max(1.0, float(d.max()))
# Triangle inequality: the member average is never below the ACDE of the ensemble mean.
assert (d_members.mean(0) - d)[off].min() > -1e-6

# %% [markdown]
# :::{note}
# The trainer uses the per-member form: `pairwise_l1(model.pairwise_mean(...))` gives one
# matrix per ensemble member, and their average is the distance it minimises (dist loss) and
# turns into $w$. By the triangle inequality the member average is never smaller than the ACDE
# of the ensemble mean, which `acde(model.mean_fn, ...)` computes; the ratio printed above says
# by how much the members disagree about the effect of $\hat z$. The paper, with one
# deterministic mean per member, does not distinguish the two.
#
# The two uses need different things: $w$ is a fixed target (no gradient) over all $B^2$
# pairs, while the dist loss needs gradients, but only at its same-trajectory pairs. So the
# trainer computes the grid of means once, takes `pairwise_l1` of it without gradient for
# $w$, and `pairwise_l1_at` (the same distances at chosen pairs only) with gradient for the
# dist loss. Values and gradients are equal up to rounding (`tests/test_training.py`); the
# backward pass skips the other pairs.
# :::
#
# ### What it costs as the batch grows
#
# In training the contexts come from the mini-batch, so the grid has $B^2$ cells for every one
# of the $n_{\mathrm{acde}}$ states: uncapped (`acde_states=None`, the smoke preset), the states
# are the batch's own $B \cdot M$ transitions and the cost grows quadratically in $B$ and more;
# the book and study presets cap them at 32 states and one ensemble member (the next section,
# "Cheaper: a subset of the states", measures what that costs in accuracy). Here we take
# $n_{\mathrm{acde}} = B$ states and time three ways to fill the grid, all without gradients,
# keeping the best of a few repetitions:
#
# - a per-pair Python loop, the straightforward translation of eq. 5 (two model calls on the
#   $n_{\mathrm{acde}}$ states for each of the $B(B-1)/2$ pairs);
# - `acde(model.mean_fn, ...)`: one call on $n_{\mathrm{acde}} \cdot B$ rows through the whole
#   network;
# - the late-injection fast path, `pairwise_l1(model.pairwise_mean(...).mean(0))`.


# %%
def acde_per_pair_loop(mean_fn, obs, act, z):
    """Teaching baseline, NOT how ria_core does it: eq. 5 pair by pair, two model calls each.

    ``obs [n_acde, D_s]``, ``act [n_acde, D_a]``, ``z [B, D_z]`` -> ``[B, B]``.
    """
    n_ctx = len(z)
    out = torch.zeros(n_ctx, n_ctx)
    for i in range(n_ctx):
        for j in range(i + 1, n_ctx):
            mu_i = mean_fn(obs, act, z[i].expand(len(obs), -1))
            mu_j = mean_fn(obs, act, z[j].expand(len(obs), -1))
            out[i, j] = out[j, i] = (mu_i - mu_j).abs().mean()
    return out


def best_time(fn, repeats=REPEATS):
    """Smallest wall time of ``repeats`` calls of ``fn()``, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


pool = dataset.batch(rng.choice(len(dataset), size=max(TIMING_B + LOOP_B), replace=False))
with torch.no_grad():
    z_pool = model.encode(pool.history)
    d_loop = acde_per_pair_loop(model.mean_fn, pool.obs[:8], pool.act[:8], z_pool[:8])
    d_ref = acde(model.mean_fn, pool.obs[:8], pool.act[:8], z_pool[:8])
print(f"loop vs acde, B = 8: largest difference {(d_loop - d_ref).abs().max():.2e}")

# One thread while timing: on a busy machine torch's thread pool can wait for cores far longer
# than these small computations take, which would measure the machine, not the algorithm.
threads = torch.get_num_threads()
torch.set_num_threads(1)
timings = {"loop": {}, "acde": {}, "fast": {}}
with torch.no_grad():
    for n in sorted(set(TIMING_B + LOOP_B)):
        o, a, zz = pool.obs[:n], pool.act[:n], z_pool[:n]
        timings["acde"][n] = best_time(lambda o=o, a=a, zz=zz: acde(model.mean_fn, o, a, zz))
        timings["fast"][n] = best_time(
            lambda o=o, a=a, zz=zz: pairwise_l1(model.pairwise_mean(o, a, zz).mean(0))
        )
        if n in LOOP_B:
            timings["loop"][n] = best_time(
                lambda o=o, a=a, zz=zz: acde_per_pair_loop(model.mean_fn, o, a, zz), repeats=1
            )
torch.set_num_threads(threads)
for n in sorted(timings["acde"]):
    row = f"B = n_acde = {n:4d}:  acde {1e3 * timings['acde'][n]:8.2f} ms"
    row += f"   fast path {1e3 * timings['fast'][n]:8.2f} ms"
    if n in timings["loop"]:
        row += f"   loop {1e3 * timings['loop'][n]:9.1f} ms"
        row += f"   (loop / acde = {timings['loop'][n] / timings['acde'][n]:.0f}x)"
    print(row)

# %% tags=["remove-cell"]
assert (d_loop - d_ref).abs().max() < 1e-5
# "The loop is slower already at small B": by a wide margin (8x to 85x where this was written).
assert all(timings["loop"][n] > timings["acde"][n] for n in LOOP_B), timings

# %%
fig = plot_cost_curves(
    timings,
    labels={
        "loop": "per-pair loop",
        "acde": "acde (one call)",
        "fast": "pairwise_mean + pairwise_l1",
    },
    guide="acde",
    title=f"cost of the ACDE matrix ({SCALE} model, no gradients, 1 CPU thread)",
)
fig.axes[0].set_xlabel(r"batch size $B$ (= number of states $n_{\mathrm{acde}}$)")
plt.show()
big = TIMING_B[-1]
print(f"at B = {big}: acde / fast path = {timings['acde'][big] / timings['fast'][big]:.1f}x")

# %% [markdown]
# The loop pays Python and call overhead for every pair, so it is slower by the factor printed
# above already at small B, and it needs $B(B-1)$ model calls. The single call does work
# proportional to its $B^2$ rows: for small B a fixed overhead hides that, for large B its
# curve approaches the $B^2$ guide (or gets steeper once the `[n_acde B, hidden]` activations
# no longer fit in the CPU's caches). The fast path skips the trunk on the
# $n_{\mathrm{acde}} \cdot B$ rows, so it gains most for a deep network; the smoke-scale network
# is tiny and there is little to save, the book-scale one has the paper's size (5 members, 4
# hidden layers of 200 units); the printout gives the gain at the largest B. Timings are from
# whatever machine built this page, so apart from the loop's large handicap the shapes of the
# curves are what to read, not their values.
#
# ## Cheaper: a subset of the states
#
# The cost is proportional to the number of states $n_{\mathrm{acde}}$.
# `acde(..., n_states=n)` averages over a random subset of $n$ of the $n_{\mathrm{acde}}$
# states, drawn without replacement: each state is equally likely to be picked, so the
# estimate is **unbiased** (its expectation is the full average), and its spread follows the
# finite-population formula of survey sampling {cite:p}`cochran1977sampling`: the standard
# deviation of a mean of $n$ out of $n_{\mathrm{acde}}$ values is proportional to
# $\sqrt{(n_{\mathrm{acde}} - n) / (n (n_{\mathrm{acde}} - 1))}$. Below, the relative error
# $\|d_n - d\| / \|d\|$ (Frobenius norm) of single draws, and of the average of all draws at
# each $n$, against the ACDE `d` of the trained model from all $n_{\mathrm{acde}} = B$ states of
# the batch (for every second context of the batch, to halve the cost).

# %%
n_total = len(batch.obs)
N_STATES = [n for n in (2, 4, 8, 16, 32, 64) if n < n_total]
# Every second context keeps all trajectories and halves the cost; the states stay all B.
ctx = slice(None, None, 2)
d_ref = d[ctx, ctx]
gen = torch.Generator().manual_seed(0)
errors, mean_errors = {}, {}
with torch.no_grad():
    for n in N_STATES:
        draws = torch.stack(
            [
                acde(model.mean_fn, batch.obs, batch.act, z[ctx], n_states=n, generator=gen)
                for _ in range(N_DRAWS)
            ]
        )
        errors[n] = ((draws - d_ref).norm(dim=(-2, -1)) / d_ref.norm()).numpy()
        mean_errors[n] = float((draws.mean(0) - d_ref).norm() / d_ref.norm())

fig = plot_subsample_errors(errors, mean_errors, n_total)
plt.show()
for n in N_STATES:
    print(
        f"n = {n:3d}: relative error of one draw {errors[n].mean():.3f}, "
        f"of the average of {N_DRAWS} draws {mean_errors[n]:.3f}"
    )

# %% tags=["remove-cell"]
single = np.array([errors[n].mean() for n in N_STATES])
fpc = np.sqrt((n_total - np.array(N_STATES)) / (np.array(N_STATES) * (n_total - 1)))
# Falls with n, at the finite-population rate or faster (the curve is anchored at the first n).
assert single[-1] < 0.5 * single[0], single
assert single[-1] < 1.5 * single[0] * fpc[-1] / fpc[0], (single, fpc)
# The average of the draws is closer than a typical single draw, at every n.
assert all(mean_errors[n] < errors[n].mean() for n in N_STATES), (mean_errors, errors)

# %% [markdown]
# The single-draw error falls as $n$ grows, at about the rate of the finite-population curve
# or faster, and the average of the draws is closer to the full ACDE than a typical single draw:
# the errors of different draws cancel, as they do for an unbiased estimate. (They cancel slowly
# when a few unusual states dominate the spread, which is common for a learned model.) In
# training a fresh subset is drawn at every step, so the errors also average out over steps.
#
# The book scale trains with `acde_states` states and `acde_members` randomly chosen ensemble
# members per step (the per-member form of the note above, from one member instead of all);
# the smoke scale uses the whole batch and all members. The printout gives this build's values
# and the size of the member error on this batch.

# %%
print(f"this scale trains with acde_states = {cfg.acde_states}, acde_members = {cfg.acde_members}")
member_err = (d_members - d_members.mean(0)).norm(dim=(-2, -1)) / d_members.mean(0).norm()
print(
    "relative error of one member's ACDE vs the member average: "
    + ", ".join(f"{e:.3f}" for e in member_err.tolist())
)

# %% tags=["remove-cell"]
assert Config.for_scale("smoke").acde_states is None
assert Config.for_scale("smoke").acde_members is None
assert Config.for_scale("book").acde_states is not None
assert Config.for_scale("book").acde_members == 1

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

# %%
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
print(f"AUROC of w for same-trajectory pairs: {w_auroc:.3f}")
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
# $w$ is a monotone function of $d$, so its AUROC equals that of $-d$ above: the mapping
# changes how *strongly* the relation loss treats a pair as positive, not which pairs look
# alike. $\beta$ sets that strength: with a small $\beta$ only near-identical contexts count
# as similar and eq. 6 approaches the plain relation loss of eq. 2 (all other pairs pushed
# apart); with a large $\beta$ the weights of all pairs move towards 1 and more of them are
# pulled together (the printout: the mean $w$ of pairs of different trajectories grows with
# $\beta$). Because $d$ is divided by its own spread, $w$ says how close a pair is *relative to
# the rest of the batch*: even a batch of identical environments gets some pairs with small
# $w$.
#
# ### Exercise 3: similarity by hand
#
# Compute $w$ for the batch distance `d` with $\beta = 0.3$ directly from the formula above
# (population standard deviation over all $B^2$ entries), and store the `[B, B]` tensor in
# `answer_3`. It is compared with `similarity_weights`.

# %%
answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    answer_3 = torch.exp(-d / (0.3 * d.std(correction=0)))

# %%
expected_3 = similarity_weights(d, beta=0.3)
hint_3 = "the population std (correction=0) over all B^2 entries of d"
if check("answer_3", answer_3, expected_3, tol=1e-4, hint=hint_3):
    print(f"w from {float(answer_3.min()):.3f} to {float(answer_3.max()):.3f}")

# %% [markdown]
# ## Summary
#
# - The CDE of eq. 4 is a difference of two model predictions at one state and action; the
#   ACDE of eq. 5 averages its size over the mini-batch's states and, in `ria_core`, over the
#   (normalised) state dimensions. `acde(mean_fn, obs, act, z)` returns the $B \times B$ matrix.
# - For a model linear in $z$ the ACDE is $\mathrm{mean}|C(z^i - z^j)|$, independent of the
#   states. When the effect of $z$ depends on the state it can change sign, so the absolute
#   value must be taken before averaging, and the states averaged over matter: the paper uses
#   the data's own states.
# - The matrix is computed in one call on $n_{\mathrm{acde}} \cdot B$ rows, or, with late
#   injection, by `model.pairwise_mean` (trunk on the $n_{\mathrm{acde}}$ states, a broadcast
#   for the context) and `pairwise_l1`; a per-pair loop is much slower. With
#   $n_{\mathrm{acde}} = B$ the cost grows as $B^2$.
# - The ACDE separates settings only partly: the stored study runs reach an AUROC of $w$ of
#   about 0.8 after 3,000 gradient steps, so a batch with few same-setting pairs can put two
#   trajectories of one setting farther apart than different settings. The chapter counts how
#   often this build's model inverts the order.
# - Averaging over a random subset of `n_states` states is unbiased, with a relative error
#   that shrinks like $\sqrt{(n_{\mathrm{acde}} - n) / (n (n_{\mathrm{acde}} - 1))}$.
# - `similarity_weights` turns distances into $w = \exp(-d / (\beta\,\mathrm{std}(d)))$, a
#   scale-free, detached target for eq. 6; $\beta$ sets how many pairs count as similar.
#
# ## References
#
# - {cite:t}`guo2022relational`: Section 3.4, eqs. 3-6.
# - {cite:t}`pearl2001direct`: the controlled direct effect.
# - {cite:t}`pearl2016causal`: averaging effects over a population of states.
# - {cite:t}`chua2018deep`: the ensemble model $\hat f$.
# - {cite:t}`cochran1977sampling`: sampling without replacement and the finite-population
#   correction.
