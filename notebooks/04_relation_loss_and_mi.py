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
# # The relation loss and mutual information
#
# RIA's encoder learns its contexts partly from a *relation loss*: a classifier, the relational
# head, is trained to tell whether two contexts come from the same trajectory. This chapter
# writes that loss (eq. 2) and its intervention version (eq. 6). It reads eq. 6 as a
# cross-entropy with a soft target, links the classifier to mutual information, and tests that
# link on Gaussians with a known answer. It ends with a flaw of the paper's head: it cannot say
# "close means same".

# %% tags=["hide-input"]
# %matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import Markdown, display

from ria_core import (
    LOGIT_COLUMNS,
    Config,
    TransitionSCM,
    acde,
    cached_run,
    chapter_card,
    check,
    check_form,
    classifier_mi_details,
    clustered_contexts,
    current_scale,
    fit_head_and_measure,
    gaussian_mi,
    head_notes,
    live_head_summary,
    load_losses,
    load_results,
    relation_loss,
    sample_correlated_gaussians,
    similarity_weights,
    solutions_enabled,
)

SCALE = current_scale()
# The MI estimator trains a small classifier per point; smoke runs fewer points, smaller data.
if SCALE == "smoke":
    N_PAIRS, EPOCHS = 2000, 150
    RHOS = (0.0, 0.5, 0.8, 0.95)
    HEADS = ("mlp", "concat")
    DIMS = (1, 5, 20)
else:
    N_PAIRS, EPOCHS = 5000, 300
    RHOS = (0.0, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
    HEADS = ("mlp", "symmetric", "concat")
    DIMS = (1, 2, 5, 10, 20)
rng = np.random.default_rng(0)
print("scale:", SCALE)

# %% tags=["remove-input"]
chapter_card("04_relation_loss_and_mi")

# %% [markdown]
# **Core:** the relation loss (eq. 2), its soft target (eq. 6), the classifier as an MI estimate,
# and what an additive head cannot say. On a first reading you can skip the section on where the
# estimator is biased and the stored study runs at the end.
#
# **You need** binary cross-entropy and logits, the ACDE of eq. 5 (chapter 2), and the definition
# $I(X; Y) = \mathbb{E}_{p(x, y)}[\log p(x, y) / (p(x) p(y))]$.
#
# ## The relation loss (eq. 2)
#
# The encoder turns each history window into a context $\hat z^i$. A mini-batch of $B$ contexts
# gives $B(B - 1)$ ordered pairs $(i, j)$, $i \ne j$ (the paper writes $N$ for the batch size).
# The {term}`relational head` $h$ {cite:p}`patacchiola2020self` maps a pair
# $[\hat z^i, \hat z^j]$ to a score in $(0, 1)$: its belief that the two belong together. With
# $y^{i,j} = 1$ when both come from the same trajectory (positives) and $0$ otherwise
# (negatives), the relation loss is the binary cross-entropy
#
# \begin{align*}
# \mathcal{L}^{relation}_{\varphi, \phi} = -\frac{1}{B(B-1)} \sum_{i=1}^{B} \sum_{j=1}^{B}
#   \Big[ & y^{i,j} \log h([\hat z^i, \hat z^j]; \varphi) \\
#   & + (1 - y^{i,j}) \log \big(1 - h([\hat z^i, \hat z^j]; \varphi)\big) \Big]. \tag{2}
# \end{align*}
#
# `relation_loss(logits, same, w=None)` computes it from the $B \times B$ head logits
# ($h = \mathrm{sigmoid}(\text{logit})$) and the boolean matrix `same` $= y$, over pairs $i \ne j$.
#
# A toy batch: 6 trajectories of 3 contexts each, from two environments (trajectories 0-2 and
# 3-5). A head that says 0.5 to every pair pays $\log 2 \approx 0.693$ per pair. A head that knows
# only the share $p$ of positive pairs, and says $p$ to every pair, pays less: the **base rate**
# $H(p) = -p \log p - (1 - p) \log(1 - p)$. That, not $\log 2$, is the line a relation loss must
# get below to show the head tells pairs apart. A head that recognises trajectories pays much
# less than either.

# %%
N_TRAJ, PER_TRAJ = 6, 3
traj = np.repeat(np.arange(N_TRAJ), PER_TRAJ)  # [B] trajectory of each context
env = (traj >= N_TRAJ // 2).astype(int)  # [B] environment (hidden from the method)
same = torch.tensor(traj[:, None] == traj[None, :])  # [B, B] y^{i,j}
n_ctx = len(traj)

uninformed = torch.zeros(n_ctx, n_ctx)
p_positive = (PER_TRAJ - 1) / (n_ctx - 1)  # share of positive pairs i != j
base_rate = torch.full((n_ctx, n_ctx), float(torch.logit(torch.tensor(p_positive))))
informed = torch.where(same, 3.0, -3.0)
print(f"eq. 2, all logits 0:            {relation_loss(uninformed, same):.3f}")
print(
    f"eq. 2, every pair p = {p_positive:.3f}:  {relation_loss(base_rate, same):.3f}, the base rate"
)
print(f"eq. 2, logits +-3 by y^(i,j):   {relation_loss(informed, same):.3f}")

# %% tags=["remove-cell"]
assert abs(float(relation_loss(uninformed, same)) - np.log(2)) < 1e-6
_h = -p_positive * np.log(p_positive) - (1 - p_positive) * np.log(1 - p_positive)
assert abs(float(relation_loss(base_rate, same)) - _h) < 1e-5
assert p_positive == 2 / 17 and _h < 0.6 * np.log(2)
# The constant p is the best constant: a little more or less costs more.
for _p in (0.5 * p_positive, 1.5 * p_positive):
    _other = torch.full((n_ctx, n_ctx), float(torch.logit(torch.tensor(_p))))
    assert float(relation_loss(_other, same)) > float(relation_loss(base_rate, same))
assert float(relation_loss(informed, same)) < 0.5 * float(relation_loss(base_rate, same))

# %% [markdown]
# Eq. 2 pulls together contexts of one trajectory and pushes apart *all* others. That includes
# other trajectories of the same environment (here, trajectories 0 and 1). The intervention
# addresses this.
#
# ## The intervention version (eq. 6) and its soft target
#
# The ACDE of eq. 5 gives a distance $d^{i,j}$ between contexts. It becomes a similarity
# $w^{i,j} = \exp(-d^{i,j} / \beta) \in (0, 1]$, after normalising $d$ by its batch spread. Eq. 6
# lets similar contexts of *different* trajectories count partly as positives:
#
# \begin{align*}
# \mathcal{L}^{i\text{-}relation}_{\varphi, \phi}
#   &= -\frac{1}{B(B-1)} \sum_{i=1}^{B} \sum_{j=1}^{B} \Big[ \\
#   &\qquad \big[y^{i,j} + (1 - y^{i,j})\, w^{i,j}\big] \log h([\hat z^i, \hat z^j]; \varphi) \\
#   &\qquad + (1 - y^{i,j})(1 - w^{i,j}) \log \big(1 - h([\hat z^i, \hat z^j]; \varphi)\big)
#     \Big]. \tag{6}
# \end{align*}
#
# Write $t^{i,j} = y^{i,j} + (1 - y^{i,j})\, w^{i,j}$. Then $1 - t^{i,j} = (1 - y^{i,j})(1 -
# w^{i,j})$, exactly the weight of the second term. **Eq. 6 is eq. 2 with the hard label $y$
# replaced by the soft target $t$.** Same-trajectory pairs keep target 1; other pairs get target
# $w$. `relation_loss(logits, same, w)` implements it that way.
#
# In {numref}`fig-soft-target` the toy batch's contexts are simulated: the environment's $Z$,
# plus an offset per trajectory (the "redundant information"), plus noise. The ACDE comes from
# chapter 2's SCM, and `similarity_weights` turns it into $w$. Pairs from the same environment
# get a high $w$ even across trajectories.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The toy batch of 18 contexts (6 trajectories of 3, two environments). Left: the label y of eq. 2 (same trajectory). Middle: the similarity w from the ACDE. Right: the soft target t of eq. 6.", "name": "fig-soft-target"}, "image": {"alt": "Three 18 by 18 heat maps from 0 (dark) to 1 (light). Left: six small light blocks on the diagonal. Middle: two large light blocks, one per environment, with darker cells between them. Right: the six small blocks at 1 inside the two large blocks, which are light but below 1."}}
scm = TransitionSCM()
z_env = np.array([-1.0, 1.0])[env]
z_hat = z_env + 0.2 * rng.standard_normal(N_TRAJ)[traj] + 0.05 * rng.standard_normal(n_ctx)
states = scm.sample(256, rng)
d = acde(
    scm.as_mean_fn(),
    torch.tensor(states["S"][:, None]),
    torch.tensor(states["A"][:, None]),
    torch.tensor(z_hat[:, None]),
)
w = similarity_weights(d, beta=0.6)
y = same.double()
t = y + (1 - y) * w  # the soft target, shown for the figure

fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), layout="constrained")
for ax, mat, title in zip(
    axes,
    (y, w, t),
    ("$y$ (same trajectory)", "$w = \\exp(-d/\\beta)$", "$t = y + (1-y)w$"),
    strict=True,
):
    im = ax.imshow(mat.numpy(), vmin=0, vmax=1, cmap="magma")
    ax.set(title=title, xlabel="context $j$")
axes[0].set_ylabel("context $i$")
fig.colorbar(im, ax=axes, shrink=0.8)
plt.show()

# %% tags=["remove-cell"]
# "Pairs from the same environment get high w even across trajectories."
same_env_other_traj = (env[:, None] == env[None, :]) & ~same.numpy()
assert w.numpy()[same_env_other_traj].mean() > 0.5, w
assert w.numpy()[same_env_other_traj].min() > w.numpy()[env[:, None] != env[None, :]].max(), w

# %% [markdown]
# What does the head learn from a soft target? For one pair the loss is
# $-[t \log h + (1 - t) \log(1 - h)]$. Its derivative $-t/h + (1 - t)/(1 - h)$ vanishes at
# $h = t$. So the best head *predicts the similarity*: $h \to 1$ for same-trajectory pairs and
# $h \to w$ for the others. {numref}`fig-soft-target-loss` draws the loss of one negative pair
# with target $t$; each curve is least at $h = t$. Its least value (dotted) is $H(t)$, above 0
# for $0 < t < 1$. So an eq. 6 loss is read against its base rate and its floor, not against 0.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The eq. 6 loss of one pair of different trajectories against the head's output h, for four targets t. Each curve is least at h = t (dot); the dotted line of each colour is that least value, H(t).", "name": "fig-soft-target-loss"}, "image": {"alt": "Four convex curves of loss against h from 0 to 1. The curve for t = 0 is least at the left end, t = 1 at the right end, t = 0.3 and t = 0.7 in between at h = 0.3 and h = 0.7, where horizontal dotted lines mark minima above zero."}}
h_grid = torch.linspace(0.01, 0.99, 197)
two_different = torch.eye(2, dtype=torch.bool)  # the off-diagonal pairs are negatives
fig, ax = plt.subplots(figsize=(5.5, 3.6))
minimiser = {}  # target t -> the grid's h of least loss
floors = {}  # target t -> (the loss at h = t, the curve's least loss on the grid)
for target in (0.0, 0.3, 0.7, 1.0):
    w_pair = torch.full((2, 2), target)
    losses = [
        float(relation_loss(torch.full((2, 2), float(torch.logit(h))), two_different, w_pair))
        for h in h_grid
    ]
    line = ax.plot(h_grid, losses, label=f"t = {target}")[0]
    best = int(np.argmin(losses))
    minimiser[target] = float(h_grid[best])
    ax.plot(h_grid[best], losses[best], "o", color=line.get_color())
    # The pair's base rate H(t): its loss at h = t (t = 0 and 1 at the grid's ends).
    h_t = torch.tensor(min(max(target, 0.01), 0.99))
    floor = float(relation_loss(torch.full((2, 2), float(torch.logit(h_t))), two_different, w_pair))
    floors[target] = (floor, losses[best])
    ax.axhline(floor, color=line.get_color(), ls=":", lw=1)
ax.set(xlabel="head output $h$", ylabel="eq. 6 loss of the pair (nats)", ylim=(0, 3))
ax.set_title("a soft target t is learned as h = t", fontsize=10)
ax.legend()
plt.show()

# %% tags=["remove-cell"]
# Each curve is least at h = t (within the grid's spacing; t = 0 and 1 at the grid's ends).
spacing = float(h_grid[1] - h_grid[0])
for target, h_best in minimiser.items():
    assert abs(h_best - min(max(target, 0.01), 0.99)) <= spacing, (target, h_best)
# The dotted lines: each curve's least value is its loss at h = t, H(t), above 0 for 0 < t < 1.
for target, (floor, least) in floors.items():
    assert abs(least - floor) < 1e-3, (target, floor, least)
    assert (floor > 0.5) if 0 < target < 1 else (floor < 0.02), (target, floor)

# %% [markdown]
# ## From a classifier to mutual information
#
# The paper's appendix reads eq. 2 through mutual information. Let $C = 1$ say that a pair
# $(x, y)$ was drawn from the joint $P_{XY}$, and $C = 0$ that it was drawn from the product of
# the marginals $P_X P_Y$. Bayes' rule turns the density ratio into a classifier's odds:
#
# $$
# I(X; Y) = \mathbb{E}_{P_{XY}}\Big[\log \frac{p(x, y \mid C = 1)}{p(x, y \mid C = 0)}\Big]
#   = \mathbb{E}_{P_{XY}}\Big[\log \frac{p(C = 0)\, p(C = 1 \mid x, y)}
#       {p(C = 1)\, p(C = 0 \mid x, y)}\Big].
# $$
#
# The prior ratio $r = p(C=0)/p(C=1)$ is the number of product pairs per joint pair in training.
# The posterior odds are what a classifier $h$ trained with the cross-entropy learns: its logit.
# So, over $n_{\mathrm{joint}}$ held-out joint pairs {cite:p}`tsai2020neural`,
#
# $$
# \hat I(X; Y) = \frac{1}{n_{\mathrm{joint}}} \sum_{l=1}^{n_{\mathrm{joint}}}
#   \Big[\log r + \operatorname{logit} h(x_l, y_l)\Big].
# $$
#
# In eq. 2 the "joint" pairs are two contexts of one trajectory. The "product" pairs are contexts
# of two different trajectories. Training the encoder to make this classification easy maximises
# an estimate of the mutual information between contexts of one trajectory. It keeps what a
# trajectory's windows share.
#
# :::{admonition} How `classifier_mi` fits the estimator
# :class: dropdown
# `ria_core.teaching.mi.classifier_mi` splits the pairs into training and held-out parts. Each
# epoch it draws fresh product pairs $(x_i, y_{\pi(i)})$ with random permutations $\pi$, and fits
# $h$ by full-batch Adam on the cross-entropy. It then averages $\log r + \text{logit}$ over the
# held-out joint pairs. Held-out, because on the training positives an overfitted classifier
# would report memorisation as information.
# :::
#
# ## Checking the estimator on correlated Gaussians
#
# For $D$ independent pairs of standard Gaussians with correlation $\rho$, the MI is known:
# $I(X; Y) = -\frac{D}{2} \log(1 - \rho^2)$ (`gaussian_mi`). {numref}`fig-mi-gaussians` compares
# three heads of the classifier on $D = 1$: an MLP on $[x, y]$ (`"mlp"`); the paper's relational
# head, one linear layer on $[x, y]$ (`"concat"`); and, at book scale only, a distance-based head
# $b - \operatorname{softplus}(s) \lVert P x - P y \rVert^2$ (`"symmetric"`).

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The classifier's MI estimate against the true MI of two correlated Gaussians (D = 1), for each head of the classifier. The table below gives the numbers.", "name": "fig-mi-gaussians"}, "image": {"alt": "Line plot of MI in nats against the correlation rho. The black truth curve rises steeply towards rho = 1. The MLP head's points follow it; the concat head's points stay at zero; at book scale the symmetric head's points lie in between."}}
estimates = {head: [] for head in HEADS}
for rho in RHOS:
    x, y_ = sample_correlated_gaussians(N_PAIRS, rho, 1, rng)
    for head in HEADS:
        res = classifier_mi_details(x, y_, epochs=EPOCHS, head=head, seed=1)
        estimates[head].append(res.mi)
mi_table = pd.DataFrame(
    {"truth": [gaussian_mi(r) for r in RHOS], **{f"head = {h!r}": estimates[h] for h in HEADS}},
    index=pd.Index(RHOS, name="rho"),
)

rho_dense = np.linspace(0, max(RHOS), 200)
fig, ax = plt.subplots(figsize=(6, 3.8))
ax.plot(rho_dense, [gaussian_mi(r) for r in rho_dense], "k-", label="truth")
for head, marker in zip(HEADS, "os^", strict=False):
    ax.plot(RHOS, estimates[head], marker, ls=":", label=f"classifier, head = {head!r}")
ax.set(xlabel=r"correlation $\rho$", ylabel="MI (nats)", title="MI estimate vs truth, D = 1")
ax.legend()
plt.show()

# %% tags=["hide-input"]
mi_table.round(3)

# %% tags=["remove-cell"]
truth = mi_table["truth"].to_numpy()
mlp, concat = np.array(estimates["mlp"]), np.array(estimates["concat"])
# The MLP head follows the truth: within 0.1 nats plus 15 % of the truth at every rho.
assert np.all(np.abs(mlp - truth) < 0.1 + 0.15 * truth), mi_table
# The additive head stays at zero, whatever the dependence.
assert np.abs(concat).max() < 0.05, mi_table
if "symmetric" in HEADS:
    # Sits in between where there is some dependence: above the additive head at every rho,
    # below the truth on average. (The best critic of |x - y| alone reaches
    # (-rho - log(1 - rho)) / 2 nats, 0.07 to 0.15 below the truth for rho = 0.6 ... 0.99.)
    symmetric = np.array(estimates["symmetric"])
    dependent = truth > 0.2
    assert np.all(symmetric[dependent] > concat[dependent] + 0.05), mi_table
    assert np.mean(truth[dependent] - symmetric[dependent]) > 0.02, mi_table

# %% [markdown]
# The MLP head follows the truth. The `"concat"` head stays at zero: its logit is $u(x) + v(y)$,
# a function of $x$ plus a function of $y$. The log density ratio of dependent variables is never
# of that form (for Gaussians it contains the product $x y$). So an additive head cannot tell
# joint pairs from product pairs at all. The distance head, in the book build only, sits in
# between. It can express "close means together" but sees $x - y$ alone, so it finds part of the
# dependence. **The capacity of $h$ bounds what the relation loss can measure.**
#
# ## Where the estimator is biased
#
# The estimator is exact for the Bayes-optimal classifier, but with finite data it errs in known
# ways. The hardest case is a large MI {cite:p}`mcallester2020formal`. In
# {numref}`fig-mi-large`, with $\rho = 0.9$ and a growing dimension $D$, the estimate follows the
# truth at $D = 1$ and falls far behind at the largest $D$.
#
# :::{admonition} The estimator's diagnostics and its three biases
# :class: dropdown
# `classifier_mi_details` also reports diagnostics, printed first below. `ratio_mean` estimates
# $\mathbb{E}_{P_X P_Y}[e^{f}]$ for the learned log ratio $f = \log r + \text{logit}$; it is 1
# for the true ratio. `mi_dv` is the Donsker-Varadhan value {cite:p}`donsker1983asymptotic`
# $\mathbb{E}_{P_{XY}}[f] - \log \mathbb{E}_{P_X P_Y}[e^f]$ of the same critic. With exact
# expectations it is a lower bound on the MI for any $f$, and equals it for the true ratio. At
# $\rho = 0.8$ and $D = 1$ both values are within 0.1 nats of the truth, and `ratio_mean` is
# close to 1: a calibrated critic.
#
# The estimator errs in three known ways:
#
# - **Too little capacity or training** underestimates (the `"concat"` head is the extreme).
# - **Overfitting** makes the classifier overconfident. Held-out pairs remove the optimistic bias
#   of the training set, but a miscalibrated ratio can still err either way. A `ratio_mean` far
#   from 1 is the warning sign.
# - **Large MI**: joint pairs lie where product pairs are exponentially rare (about $e^{-I}$ of
#   them), so the classifier sees few informative negatives. In the figure, between the smallest
#   and the largest $D$ the estimate may err either way, and `ratio_mean` ends far above 1. The
#   DV value needs the average of $e^f$ over product pairs, dominated by rare huge terms; it
#   falls even further short. More samples and more negatives per positive (`n_neg_ratio`) push
#   the limit out.
# :::

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The estimator at a large MI: correlated Gaussians with rho = 0.9 in a growing number of dimensions D. Left: the true MI, the classifier's estimate and the Donsker-Varadhan value of the same critic. Right: ratio_mean, 1 for a calibrated critic (log scale).", "name": "fig-mi-large"}, "image": {"alt": "Two line plots against the dimension D. Left: the truth rises linearly with D; the estimate follows it at D = 1 and falls far below it at the largest D; the DV value falls even lower there. Right: ratio_mean on a log scale ends far above the line at 1."}}
x, y_ = sample_correlated_gaussians(N_PAIRS, 0.8, 1, rng)
res = classifier_mi_details(x, y_, epochs=EPOCHS, seed=2)
print(f"rho = 0.8, D = 1: truth {gaussian_mi(0.8):.3f}")
for field, value in vars(res).items():
    print(f"  {field:17s} {value:.3f}")
calibrated = res

dim_est, dim_dv, dim_ratio = [], [], []
for dim in DIMS:
    x, y_ = sample_correlated_gaussians(N_PAIRS, 0.9, dim, rng)
    res = classifier_mi_details(x, y_, epochs=EPOCHS, seed=3)
    dim_est.append(res.mi)
    dim_dv.append(res.mi_dv)
    dim_ratio.append(res.ratio_mean)

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
axes[0].plot(DIMS, [gaussian_mi(0.9, dim) for dim in DIMS], "k-", label="truth")
axes[0].plot(DIMS, dim_est, "o:", label="classifier estimate")
axes[0].plot(DIMS, dim_dv, "s:", label="DV value of the same critic")
axes[0].set(xlabel="dimension $D$", ylabel="MI (nats)", title=r"$\rho = 0.9$, growing MI")
axes[0].legend()
axes[1].semilogy(DIMS, dim_ratio, "o:")
axes[1].axhline(1.0, color="k", lw=0.8)
axes[1].set(xlabel="dimension $D$", ylabel="ratio_mean", title="calibration (1 is ideal)")
fig.tight_layout()
plt.show()

# %% tags=["hide-input"]
dim_table = pd.DataFrame(
    {
        "truth": [gaussian_mi(0.9, dim) for dim in DIMS],
        "estimate": dim_est,
        "DV value": dim_dv,
        "ratio_mean": dim_ratio,
    },
    index=pd.Index(DIMS, name="D"),
)
dim_table.round(3)

# %% tags=["remove-cell"]
# The box: at rho = 0.8 the estimate and the DV value are close to the truth, and the learned
# ratio is calibrated (ratio_mean near 1).
assert abs(calibrated.mi - gaussian_mi(0.8)) < 0.1, calibrated
assert abs(calibrated.mi_dv - gaussian_mi(0.8)) < 0.1, calibrated
assert abs(calibrated.ratio_mean - 1) < 0.2, calibrated
dim_truth = dim_table["truth"].to_numpy()
# First follows the truth (D = 1), then falls behind (largest D); ratio_mean ends far above 1.
assert abs(dim_est[0] - dim_truth[0]) < 0.1 + 0.15 * dim_truth[0], dim_table
assert dim_est[-1] < 0.8 * dim_truth[-1], dim_table
assert dim_ratio[-1] > 1.5 and dim_ratio[-1] > 1.5 * dim_ratio[0], dim_table
# The DV value falls short of the truth at the largest D, by more than the estimate.
assert dim_dv[-1] < dim_est[-1], dim_table

# %% [markdown]
# ## The relational head as that classifier
#
# RIA's relational head is trained exactly like this classifier. Its "joint" pairs are two
# contexts of one trajectory, its "product" pairs contexts of different trajectories, and its
# loss is eq. 2 (or eq. 6). So the lesson of the Gaussians carries over: what the relation loss
# can teach depends on what the head can express. And the head matters twice, because the
# encoder learns from the relation loss only through the head.
#
# ### What an additive head cannot say
#
# The paper's head is one linear layer on $[\hat z^i, \hat z^j]$. Split its weight into the half
# that multiplies $\hat z^i$ and the half that multiplies $\hat z^j$:
#
# $$
# \operatorname{logit}(\hat z^i, \hat z^j) = u(\hat z^i) + v(\hat z^j) + c,
# \qquad u(z) = w_1^\top z, \quad v(z) = w_2^\top z.
# $$
#
# This is the additive form that saw no dependence in the Gaussians. For any two contexts $a$
# and $b$,
#
# $$
# \operatorname{logit}(a, a) + \operatorname{logit}(b, b)
#   = \operatorname{logit}(a, b) + \operatorname{logit}(b, a).
# $$
#
# The two "same" pairs and the two "different" pairs always have the same total score. So if
# both same pairs score above a threshold, at least one different pair does too. The head cannot
# express "close means same". When every context has as many positives as every other, the best
# additive head predicts the *base rate* for every pair. At that optimum the loss no longer
# changes with $\hat z$: the relation loss leaves the encoder with no gradient.
#
# `ria_core` also has a head that can express similarity,
# $\operatorname{logit} = b - \operatorname{softplus}(s)\,\lVert P \hat z^i - P \hat z^j \rVert^2$
# (`SymmetricRelationalHead`, in the methods whose name ends in `_symmetric`). We compare the two
# on fixed contexts: 4 clusters of 8 contexts in 10 dimensions that overlap a little, labelled
# "same cluster". `fit_head_and_measure` fits only the head's parameters to eq. 2. It then
# reports the loss, the base-rate loss, the pair AUROC (0.5 is chance), and the size of the
# loss's gradient with respect to the contexts (`tests/test_head_gradient.py` checks the same).

# %%
z_fixed, same_cluster = clustered_contexts(n_clusters=4, per_cluster=8, dim=10)
head_fit = pd.DataFrame(
    {kind: fit_head_and_measure(kind, z_fixed, same_cluster) for kind in ("concat", "symmetric")}
).T
head_fit.style.format("{:.3g}")

# %% tags=["remove-cell"]
concat_fit, symmetric_fit = head_fit.loc["concat"], head_fit.loc["symmetric"]
base_rate_loss = concat_fit["base-rate loss"]
assert abs(concat_fit["loss"] - base_rate_loss) < 1e-3, concat_fit
assert abs(concat_fit["pair AUROC"] - 0.5) < 0.1, concat_fit
assert concat_fit["gradient norm to z"] < 1e-4, concat_fit
assert symmetric_fit["loss"] < 0.5 * base_rate_loss, symmetric_fit
assert symmetric_fit["pair AUROC"] > 0.95, symmetric_fit
assert symmetric_fit["gradient norm to z"] > 1e-2, symmetric_fit

# %% [markdown]
# The concat head ends at the base-rate loss, with a pair AUROC at chance. The gradient it leaves
# for the contexts is practically zero: however the encoder moved them, this loss would not
# notice. The symmetric head separates the pairs (AUROC near 1, loss well below the base rate).
# It keeps a clear gradient, which points towards tighter clusters (the test checks this).
#
# ### The heads of the trained pendulum models
#
# Now the heads of trained pendulum models (the cached runs of chapters 5-7): `ria` and
# `no_intervention` with the paper's head, and `ria_symmetric` with the symmetric one.
# `live_head_summary` evaluates each head on contexts of fresh episodes. It reports the mean
# logit for three kinds of pairs and the pair AUROC for same-environment pairs (pairs of one
# trajectory included, as in chapter 7). It also reads the MI estimate off the logits: $\log r$
# plus the mean logit over same-trajectory pairs. As a control, it applies the same formula to
# pairs of *different* environments, which share nothing. A head that has learned anything
# scores joint pairs above product pairs, so the estimate must exceed the control.
#
# :::{admonition} The prior ratio of a training batch, and what eq. 6 changes
# :class: dropdown
# The head was trained on batches of $B$ = `batch_size` samples, with $n_{\mathrm{seg}}$ =
# `segments_per_trajectory` from each trajectory. So each sample had $n_{\mathrm{seg}} - 1$
# positives and $B - n_{\mathrm{seg}}$ negatives: $r = (B - n_{\mathrm{seg}})/(n_{\mathrm{seg}} -
# 1)$. For `ria` and `ria_symmetric`, eq. 6 also moved same-environment pairs towards the
# positive side. So even a good head's estimate is not a clean MI between windows of one
# trajectory.
# :::

# %%
LIVE_METHODS = ("ria", "no_intervention", "ria_symmetric")
rows = {}
for method in LIVE_METHODS:
    cfg = Config.for_scale(method=method)
    result, _ = cached_run(cfg, evaluate=False, progress=False)
    rows[method] = live_head_summary(result, cfg)
live_heads = pd.DataFrame.from_dict(rows, orient="index").rename_axis("method")
display(live_heads.drop(columns="balanced").round(3).T)  # one column per method
display(Markdown(head_notes(live_heads)))

# %% tags=["remove-cell"]
# "Every context has as many partners of each kind as every other", and the concat heads' flat
# logits and estimate equal to its control (what the next paragraph says).
assert live_heads["balanced"].all(), live_heads["balanced"]
for method, row in live_heads.iterrows():
    if row["head"] == "concat":
        assert np.ptp(row[list(LOGIT_COLUMNS)].to_numpy(dtype=float)) < 1e-3, (method, row)
        assert abs(row["MI estimate (nats)"] - row["control: different env"]) < 1e-3, row

# %% [markdown]
# For the paper's head the three mean logits are equal, at every scale and after any amount of
# training. This is the additive form at work, not chance. `collect_contexts` takes the same
# number of windows from every episode and of episodes from every setting. So every context has
# as many partners of each kind as every other, and the mean of $u(\hat z^i) + v(\hat z^j) + c$
# over any kind of pair is $\bar u + \bar v + c$. The mean logit cannot tell the kinds apart, and
# neither can the MI estimate built on it. The pair AUROC, which looks at each pair rather than
# at the means, is the honest summary of what the head separates.
#
# ### The same heads in the stored study runs
#
# Would more training help the paper's head? The stored `study` runs of the research record were trained
# for more gradient steps (the printout compares them with the live models). Each run's
# `analysis.json` holds the head's pair AUROC for same-environment pairs (`head_auroc`). Below are
# the mean and standard deviation over the stored seeds, for each method with the paper's head
# next to its `_symmetric` twin.

# %%
STUDY = Path("..") / "results" / "study"
stored = load_results(STUDY)
stored = stored[stored["env"] == "pendulum"]
steps = load_losses(STUDY).groupby(["env", "method", "seed"])["steps"].sum()
stored = stored.assign(
    **{
        "head AUROC": stored["head_auroc"],
        "gradient steps": [
            int(steps["pendulum", method, seed])
            for method, seed in zip(stored["method"], stored["seed"], strict=True)
        ],
    }
)
print(
    f"gradient steps: {stored['gradient steps'].min()} to {stored['gradient steps'].max()} per "
    f"stored study run, {live_heads['gradient steps'].max()} for the live models above"
)
twins = [
    (base, f"{base}_symmetric")
    for base in ("ria", "no_intervention", "true_label")
    if {base, f"{base}_symmetric"} <= set(stored["method"])
]
stored_heads = (
    stored[stored["method"].isin([m for pair in twins for m in pair])]
    .groupby("method")["head AUROC"]
    .agg(mean="mean", std=lambda x: x.std(ddof=0), seeds="count")
    .reindex([m for pair in twins for m in pair])
)
stored_heads.round(3)

# %% tags=["remove-cell"]
assert ("ria", "ria_symmetric") in twins, twins
# "Would more training help?": the stored study runs took more steps than the live models.
assert stored["gradient steps"].min() > live_heads["gradient steps"].max(), stored
assert stored_heads.loc["ria_symmetric", "mean"] > 0.75, stored_heads
assert stored_heads.loc["ria", "mean"] < 0.7, stored_heads
assert stored_heads.loc["ria_symmetric", "mean"] > stored_heads.loc["ria", "mean"] + 0.1, (
    stored_heads
)

# %% [markdown]
# The study's budget does not rescue the paper's head. In the study runs the head of `ria` stays
# much closer to chance than the head of `ria_symmetric`, which learned to score most
# same-environment pairs above the others. The research record measures what this does to the contexts
# themselves.
#
# ## Exercises
#
# **Exercise 1.** For the toy batch (`same`, `w`) and the random logits `logits_ex` below, write
# eq. 6 directly with `torch.log` and `torch.sigmoid`. Sum both terms over the pairs $i \ne j$
# and divide by $B(B-1)$. Store the value in `answer_1` (a float).

# %%
logits_ex = torch.randn(n_ctx, n_ctx, generator=torch.Generator().manual_seed(0))
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    h_ex = torch.sigmoid(logits_ex)
    y_ex = same.float()
    target = y_ex + (1 - y_ex) * w.float()  # the soft target t; its complement is (1 - y)(1 - w)
    terms = target * torch.log(h_ex) + (1 - target) * torch.log(1 - h_ex)
    off_diagonal = ~torch.eye(n_ctx, dtype=torch.bool)
    answer_1 = float(-terms[off_diagonal].sum() / (n_ctx * (n_ctx - 1)))

# %%
check_form("answer_1", answer_1, kind=float, low=0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_1 = float(relation_loss(logits_ex, same, w.float()))
check(
    "answer_1",
    answer_1,
    expected_1,
    tol=1e-4,
    hint="only the pairs i != j, summed, divided by B(B-1), with a minus sign",
)

# %% [markdown]
# **Exercise 2.** A pair from two different trajectories has similarity $w = 0.3$. Even the best
# head pays a loss on it. Compute the *least* eq. 6 loss of this pair over all head outputs $h$,
# in nats: by calculus, or numerically with `relation_loss` on a grid as in
# {numref}`fig-soft-target-loss`. Store it in `answer_2` (a float). Compare it with the loss of a
# pair of one trajectory under a confident, right head.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    # y = 0, so t = w; the loss is least at h = t, where it is the entropy H(t).
    t_pair = 0.3
    answer_2 = -(t_pair * np.log(t_pair) + (1 - t_pair) * np.log(1 - t_pair))

# %%
check_form("answer_2", answer_2, kind=float, low=0)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
_w_pair = torch.full((2, 2), 0.3)
expected_2 = float(
    relation_loss(torch.full((2, 2), float(torch.logit(torch.tensor(0.3)))), two_different, _w_pair)
)
check(
    "answer_2",
    answer_2,
    expected_2,
    tol=1e-3,
    hint="the least loss is at h = t; evaluate the loss there",
)

# %% [markdown]
# **Exercise 3.** Read the informed head of the toy batch (`informed`, logits $\pm 3$) as an MI
# estimator. Compute the prior ratio $r$ of the batch: negative pairs per positive pair, pairs
# $i \ne j$ only, from `same`. Then compute the estimate $\log r$ plus the mean logit over the
# positive pairs. Store the estimate in `answer_3` (a float, in nats).

# %%
answer_3 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    off_diagonal = ~torch.eye(n_ctx, dtype=torch.bool)
    positives = same & off_diagonal
    r = float((~same).sum() / positives.sum())
    answer_3 = np.log(r) + float(informed[positives].mean())

# %%
check_form("answer_3", answer_3, kind=float)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
expected_3 = np.log((n_ctx - PER_TRAJ) / (PER_TRAJ - 1)) + 3.0
check(
    "answer_3",
    answer_3,
    expected_3,
    tol=1e-4,
    hint="r counts only the pairs i != j; the mean logit is over the positives",
)

# %% [markdown]
# **Question 1 (interpretation).** In the table of the trained heads, the paper's head gives all
# three kinds of pairs the same mean logit, and its MI estimate equals its control. Does this
# show that the encoder's contexts carry no information about the environment? What would you
# measure instead? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# No. The paper's head is additive, so on a balanced set of pairs its mean logit is
# $\bar u + \bar v + c$ for every kind of pair, whatever the contexts hold. The equal means are a
# property of the head, not of the contexts. To ask whether the contexts separate environments,
# measure them directly (clustering or a probe, chapter 7), or use a per-pair measure such as the
# head's pair AUROC, or a head that can express similarity.
#
# *Grading guide:* full credit says "no", names the additive form (or $\bar u + \bar v + c$, or
# the balanced pairs) as the reason, and proposes a measure of the contexts themselves or a
# per-pair one.
# :::

# %% [markdown]
# ## Summary
#
# - The relation loss (eq. 2) is a binary cross-entropy over all ordered pairs of contexts in a
#   batch, with "same trajectory" as the label. Read it against its base rate, not $\log 2$.
# - Its intervention version (eq. 6) is the same cross-entropy with the soft target
#   $t = y + (1 - y)\,w$. The best head outputs $h = t$: it predicts the causal similarity $w$
#   for pairs of different trajectories.
# - A classifier of joint against product pairs estimates mutual information,
#   $\hat I = \mathbb{E}_{\text{joint}}[\log r + \text{logit}]$. On Gaussians an MLP head
#   recovers the MI closely; an additive head sees no dependence at all. The estimate is biased
#   when the head is weak, miscalibrated, or the MI is large.
# - The paper's head is additive, so it cannot express similarity. On balanced clustered
#   contexts its optimum is the base rate, where the relation loss gives the contexts no
#   gradient. The symmetric head separates the pairs and keeps a gradient, and in the stored
#   study runs its pair AUROC stays far above the paper's head's.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sections 3.3-3.4 and the appendix "Connection between Relation
#   Loss and Mutual Information".
# - {cite:t}`tsai2020neural`: the probabilistic-classifier estimator.
# - {cite:t}`patacchiola2020self`: the relational head and its loss.
# - {cite:t}`donsker1983asymptotic`: the DV representation.
# - {cite:t}`mcallester2020formal`: why large MI is hard to estimate from samples.
