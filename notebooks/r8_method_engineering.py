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
# # Research record: engineering of the method
#
# Chapters 3 and 5 teach the ACDE and the training loop. This page records the engineering
# measurements behind them: how `ria_core` computes the $B \times B$ ACDE matrix in one call,
# what that costs as the batch grows, how accurate a subset of the states is (chapter 3); how
# the study's training budget was read off two pilot learning curves, and why an open-loop
# curve's first point is not the one-step error (chapter 5). It is for researchers who want
# to check these choices; a student can skip it.

# %% tags=["hide-input"]
# %matplotlib inline
import inspect
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import Markdown, display

from ria_core import (
    STUDY_EPOCHS,
    Config,
    SegmentSampler,
    TransitionSCM,
    acde,
    acde_per_pair_loop,
    best_time,
    cached_run,
    collected_transitions,
    current_scale,
    get_family,
    heldout_data,
    method_colors,
    open_loop_errors,
    pairwise_l1,
    plot_cost_curves,
    plot_subsample_errors,
    prediction_error,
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
cfg = Config.for_scale(method="ria")
spec = get_family(cfg.env)
print("scale:", SCALE)

# %% [markdown]
# ## Chapter 3: the ACDE matrix
#
# We take the trained RIA model of chapter 3 (`cached_run` shares it) and one training batch
# drawn the way the trainer draws it, and compute its ACDE matrix `d` with `acde`.

# %%
result, _ = cached_run(cfg, evaluate=False, progress=False)
model, dataset = result.model, result.dataset
# Chapter 3's batch exactly: the same random stream (its SCM toy draws 2,000 samples first) and
# the same order (by torque gain, then trajectory), so the measurements below are of its matrix.
TransitionSCM(z_levels=(-1.0, -0.5, 0.5, 1.0), next_z=0.2, next_sz=0.6).sample(2000, rng)
sampler = SegmentSampler(dataset, cfg.batch_size, cfg.segments_per_trajectory, rng)
index = sampler.sample_index()
params = [dataset.trajectories[i].params for i in dataset.flat["traj"][index]]
gain = np.array([3 / (p["mass"] * p["length"] ** 2) for p in params])
batch = dataset.batch(index[np.lexsort((dataset.flat["traj"][index], gain))])
with torch.no_grad():
    z = model.encode(batch.history)
    d = acde(model.mean_fn, batch.obs, batch.act, z)
off = ~np.eye(len(d), dtype=bool)
print(f"batch: B = {len(d)} samples from {len(np.unique(batch.traj))} trajectories")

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
# The smallest wall time of a few repetitions (REPEATS, unless told otherwise).
time_best = lambda fn, repeats=REPEATS: best_time(fn, repeats)  # noqa: E731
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
        timings["acde"][n] = time_best(lambda o=o, a=a, zz=zz: acde(model.mean_fn, o, a, zz))
        timings["fast"][n] = time_best(
            lambda o=o, a=a, zz=zz: pairwise_l1(model.pairwise_mean(o, a, zz).mean(0))
        )
        if n in LOOP_B:
            timings["loop"][n] = time_best(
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

# %% mystnb={"figure": {"caption": "Cost of the B x B ACDE matrix against the batch size B: a per-pair Python loop, one call of acde, and the late-injection fast path (no gradients, one CPU thread; log-log, with a B squared guide).", "name": "fig-acde-cost"}, "image": {"alt": "Log-log line plot of seconds against the batch size B for three ways to compute the ACDE matrix; the per-pair loop lies far above the two vectorised ways, and a dotted guide shows B squared growth."}}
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

# %% mystnb={"figure": {"caption": "Relative error of the ACDE estimated from a random subset of n states, against n: the mean and spread of single draws, the error of their average, and the finite-population curve.", "name": "fig-acde-subsets"}, "image": {"alt": "Plot of the relative error of the subset ACDE against the number of states n: the mean and spread of single draws, the error of the average of the draws lying below them, and a falling reference curve."}}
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
# ## Chapter 5: the study's budget, from two pilot learning curves
#
# Chapter 5 states the study's budget, 3,000 gradient steps, and what stops changing there.
# This section shows the measurement.

# %%
study_cfg = Config.for_scale("study")  # the stored study of the research record
paper_cfg = Config.for_scale("paper")
paper_steps = paper_cfg.gradient_steps(spec.episode_length)
transitions = lambda config: collected_transitions(config, spec.episode_length)  # noqa: E731

# %% [markdown]
# ### The pilot's learning curves
#
# The book's runs are short, and the paper's take hours. For the research record's study we need runs
# long enough that what they show has levelled off, and no longer. We measured it: two
# pilot pendulum runs (`ria` and `ria_symmetric`, the study preset run for twice its budget)
# recorded a learning curve: the k-means ARI (the adjusted Rand index of a k-means clustering
# with as many clusters as settings: 1 when the clusters are the settings, about 0 by chance;
# chapter 7 defines it) of the contexts of the training settings, and the one-step prediction
# error on the unseen test settings, after every few epochs. Made by
# `python bench/study_budget.py --methods ria,ria_symmetric --jobs 2` and stored in
# `bench/results/study_budget.json`:

# %% mystnb={"figure": {"caption": "The pilot learning curves behind the study budget (ria and ria_symmetric, one seed each): training-settings ARI, pooled ARI and test prediction error against gradient steps; the dashed line is the budget.", "name": "fig-study-budget"}, "image": {"alt": "Three line plots against gradient steps, one line per pilot run: the ARI on training settings, the ARI with test settings pooled, and the test prediction error on a log scale. A dashed vertical line marks the budget at 3,000 steps; the curves change little after it."}}
pilot = json.loads((Path("..") / "bench" / "results" / "study_budget.json").read_text())
budget_steps = STUDY_EPOCHS * study_cfg.steps_per_epoch
PANELS = {
    "ari_train": "ARI, training settings",
    "ari_both": "ARI, training and test settings pooled",
    "pred_error_test": "test prediction error",
}
pilot_curves = {run["method"]: pd.DataFrame(run["curve"]) for run in pilot["runs"]}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), layout="constrained")
for method, curve in pilot_curves.items():
    colour = method_colors([method])[method]
    for ax, column in zip(axes, PANELS, strict=True):
        ax.plot(curve["steps"], curve[column], marker=".", color=colour, label=method)
for ax, title in zip(axes, PANELS.values(), strict=True):
    ax.axvline(budget_steps, color="grey", ls="--", lw=0.8, label="_budget")
    ax.set(title=title, xlabel="gradient steps")
axes[2].set_yscale("log")
axes[0].legend()
plt.show()

# %%
changes, lines = {}, []
for method, curve in pilot_curves.items():
    at = curve[curve["steps"] <= budget_steps + 100].iloc[-1]  # the point at the budget
    before = curve[curve["steps"] < at["steps"]]
    later = curve[curve["steps"] > at["steps"]]
    # The largest fall of the training-settings ARI from one point to the next, before the budget.
    falls = -before["ari_train"].diff()
    dip = int(falls.idxmax())
    changes[method] = {
        "steps of the point read at the budget (the last within 100 past it)": int(at["steps"]),
        "last step": int(curve["steps"].iloc[-1]),
        "ARI at step 0": float(curve["ari_train"].iloc[0]),
        "ARI at the first point": float(curve["ari_train"].iloc[1]),
        "largest fall of the ARI before the budget": float(falls.max()),
        "ARI at the budget": float(at["ari_train"]),
        "largest later change in ARI": float((later["ari_train"] - at["ari_train"]).abs().max()),
        "largest later change in pooled ARI": float(
            (later["ari_both"] - at["ari_both"]).abs().max()
        ),
        "largest later change in test error (relative)": float(
            ((later["pred_error_test"] - at["pred_error_test"]) / at["pred_error_test"]).abs().max()
        ),
    }
    c = changes[method]
    if c["largest fall of the ARI before the budget"] > 0.1:
        fall = (
            f"before the budget it falls once by {falls.max():.2f},"
            f" to {curve['ari_train'][dip]:.2f} at {int(curve['steps'][dip]):,} steps, and is at"
            f" {curve['ari_train'][dip + 1]:.2f} again at the next point"
        )
    else:
        fall = "before the budget it never falls by more than 0.1 from one point to the next"
    peak = before["ari_both"].idxmax()
    lines.append(
        f"- `{method}`: the training-settings ARI goes from {c['ARI at step 0']:.2f} at step 0 to "
        f"{c['ARI at the first point']:.2f} at {int(curve['steps'][1]):,} steps; {fall}. The "
        f"pooled ARI is highest before the budget at {int(curve['steps'][peak]):,} steps "
        f"({curve['ari_both'][peak]:.2f}) and is {at['ari_both']:.2f} at the budget. From the "
        f"budget to {c['last step']:,} steps no ARI moves by more than "
        f"{max(c['largest later change in ARI'], c['largest later change in pooled ARI']):.2f} "
        f"and the test error by no more than "
        f"{c['largest later change in test error (relative)']:.0%}."
    )
display(Markdown("\n".join(lines)))
pd.DataFrame(changes).round(3)

# %% tags=["remove-cell"]
# The paragraph below: 2% of the paper's gradient steps, 40 episodes, 8,000 transitions.
study_share = budget_steps / paper_steps
assert 0.015 < study_share < 0.025, study_share
assert study_cfg.gradient_steps(spec.episode_length) == budget_steps
assert transitions(study_cfg) == 8000 and study_cfg.episodes_per_iteration == 40
assert study_cfg.collect == "random"
for method, c in changes.items():
    curve = pilot_curves[method]
    # "Most of the change in the first point after the start": ARI from below 0.1 to above 0.5,
    # the test error to less than a fifth.
    assert c["ARI at step 0"] < 0.1 < 0.5 < c["ARI at the first point"], (method, c)
    assert curve["pred_error_test"].iloc[1] < 0.2 * curve["pred_error_test"].iloc[0], method
    # "Not flat before the budget": some curve moves by more than 0.05 between points there.
    # "After the dashed line": within 0.05 (both ARIs) and 15% (test error) up to twice it.
    assert c["largest later change in ARI"] < 0.05, (method, c)
    assert c["largest later change in pooled ARI"] < 0.05, (method, c)
    assert c["largest later change in test error (relative)"] < 0.15, (method, c)
    assert c["last step"] >= 2 * budget_steps, (method, c)
_moves_before = [
    (
        pilot_curves[m]
        .loc[
            pilot_curves[m]["steps"]
            < c["steps of the point read at the budget (the last within 100 past it)"],
            col,
        ]
        .iloc[1:]
    )
    .diff()
    .abs()
    .max()
    for m, c in changes.items()
    for col in ("ari_train", "ari_both")
]
assert max(_moves_before) > 0.05, _moves_before
# ria's dip: the sentence printed above names it; it is a single point (the ARI is back within
# 0.05 of its level before the dip at the next point).
_c = changes["ria"]
assert _c["largest fall of the ARI before the budget"] > 0.1, _c
_r = pilot_curves["ria"]
_dip = int(
    (
        -_r.loc[
            _r["steps"] < _c["steps of the point read at the budget (the last within 100 past it)"],
            "ari_train",
        ].diff()
    ).idxmax()
)
assert abs(_r["ari_train"][_dip + 1] - _r["ari_train"][_dip - 1]) < 0.05, _r
assert all(int(c["steps"].iloc[1]) == 600 for c in pilot_curves.values())
# "Its pooled ARI settles below its peak": at the budget, 0.05 or more below the peak before it.
_before = _r[
    _r["steps"] < _c["steps of the point read at the budget (the last within 100 past it)"]
]
assert (
    _before["ari_both"].max()
    - _r.loc[
        _r["steps"] == _c["steps of the point read at the budget (the last within 100 past it)"],
        "ari_both",
    ].item()
    > 0.05
)

# %% [markdown]
# So the pilot's curves are not flat before the dashed line: most of the change comes by the
# first point after the start (600 steps), the training-settings ARI of `ria` drops once and
# recovers at the next point, and its pooled ARI settles below its peak (the lines above give
# the numbers). What the budget rests on is the part after the dashed line: from the budget to
# twice the budget, neither ARI of either run moves by more than 0.05 and the test error by no
# more than 15%. So the study stops at `STUDY_EPOCHS` x `steps_per_epoch` gradient steps, about
# 2% of the paper's protocol, where these two runs level off: changes within 0.05 of ARI and
# 15% of test error, not no change. The pilot ran two methods with one seed each; whether
# every method of the study has levelled off by the budget is for the research record's learning
# curves to show (they find `ria`'s mean training-settings ARI still rising by more than 0.05
# over the last 1,200 steps before the budget). The study's data are 40 random-action episodes (8,000
# transitions on the pendulum): random actions reach every setting's dynamics with no planner
# in the loop, and what the study measures (contexts and one-step predictions) needs data that
# cover the settings, not a good controller. The study has no planner at all: no returns,
# which are chapter 6's subject (chapter 5's configuration table's planner rows for the
# study are the preset's unused defaults).


# %% [markdown]
# ## Chapter 5: why an open-loop curve's first point is not the table's one-step error
#
# The first point of an open-loop curve ($j = 1$) is a one-step prediction from a real state,
# with $\hat z$ from the real history before it: what the one-step table measures. Yet the two
# numbers need not agree (compare the table's columns with the curves' first points). They
# average the same squared error over different transitions of the held-out episodes: the
# table (`prediction_error`) over every held-out transition, `cfg.eval_transitions` per split;
# the curve (`open_loop_errors`) over a few random start steps of each held-out episode, and only
# steps with a full history window ($t \ge k$) and $h$ steps left. Below, on fresh held-out
# test episodes drawn the way the evaluation draws them (`heldout_data`), the `ria` model's
# one-step error three ways: over every transition, over every step the curve could start
# from, and over the curve's own start steps.

# %%
ria_model = cached_run(cfg, evaluate=True, progress=False)[0].model
fresh_test = heldout_data(cfg, "test", seed=cfg.seed + 50_000)
one_step = {
    "every transition (as the table averages)": prediction_error(ria_model, fresh_test),
    "every step with a full window, t >= k": open_loop_errors(
        ria_model, fresh_test, 1, starts_per_traj=spec.episode_length
    )[0],
    "the curve's start steps (its first point)": open_loop_errors(
        ria_model, fresh_test, cfg.open_loop_horizon
    )[0],
}
starts_default = inspect.signature(open_loop_errors).parameters["starts_per_traj"].default
print(
    f"{len(fresh_test)} transitions in {fresh_test.n_trajectories} episodes; the curve starts "
    f"from {starts_default} steps of each, {starts_default * fresh_test.n_trajectories} in all"
)
for how, value in one_step.items():
    print(f"one-step test error over {how:44s} {value:.4g}")
all_rows, full_window, curve_starts = one_step.values()
print(
    f"full windows vs every transition: {full_window / all_rows - 1:+.0%}; "
    f"the curve's starts vs every transition: {curve_starts / all_rows - 1:+.0%}"
)

# %% tags=["remove-cell"]
# The paragraph below: the curve samples a few starts per episode, and over every step it could
# start from the one-step error is close to the table's average (within 30%).
assert starts_default < spec.episode_length - cfg.model.history_len
assert abs(full_window / all_rows - 1) < 0.3, one_step

# %% [markdown]
# Over every step with a full history window the one-step error is close to the average over
# all transitions (the first and second lines): leaving out each episode's first $k$ steps,
# whose windows are partly empty, changes little. The curve's own first point averages only the
# few start steps printed above, a small sample, so it can land away from the average of all of
# them (by the share printed last). The table is the estimate of the one-step error; the curves
# are for how fast the error grows with $j$.
