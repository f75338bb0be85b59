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
# **You will learn**
#
# - the relation loss of eq. 2 and its intervention version, eq. 6;
# - why eq. 6 is an ordinary binary cross-entropy with the *soft target*
#   $t = y + (1 - y)\,w$, and what the relational head learns from it;
# - the appendix's link to mutual information: a classifier that tells joint pairs from
#   product pairs estimates $I(X; Y)$ {cite:p}`tsai2020neural`;
# - how well that estimator works, checked on correlated Gaussians whose MI is known exactly,
#   and where it is biased.
# - why the paper's relational head, additive in its two inputs, cannot express similarity,
#   why at its optimum it leaves the encoder without a gradient, and what a distance-based head
#   changes.
#
# **You need** binary cross-entropy and logits, the ACDE distance of eq. 5 (previous chapters),
# and the definition of mutual information, $I(X; Y) = \mathbb{E}_{p(x, y)}
# [\log p(x, y) / (p(x) p(y))]$.

# %% tags=["hide-input"]
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from ria_core import (
    Config,
    TransitionSCM,
    acde,
    cached_run,
    check,
    classifier_mi_details,
    collect_contexts,
    current_scale,
    gaussian_mi,
    load_losses,
    load_results,
    make_relational_head,
    mi_from_logits,
    pair_auroc,
    pair_masks,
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

# %% [markdown]
# ## The relation loss (eq. 2)
#
# The relational encoder turns each history window into a context $\hat z^i$. A mini-batch of
# $B$ contexts (the paper writes $N$ for the batch size; this book writes $B$, see the notation
# page) gives $B(B - 1)$ ordered pairs $(i, j)$, $i \ne j$. The {term}`relational head` $h$
# {cite:p}`patacchiola2020self` maps a pair, concatenated as $[\hat z^i, \hat z^j]$, to a score in
# $(0, 1)$: its belief that the two contexts belong together. With $y^{i,j} = 1$ when both come from
# the same trajectory (positives) and $0$ otherwise (negatives), the relation loss is the binary
# cross-entropy
#
# \begin{align*}
# \mathcal{L}^{relation}_{\varphi, \phi} = -\frac{1}{B(B-1)} \sum_{i=1}^{B} \sum_{j=1}^{B}
#   \Big[ & y^{i,j} \log h([\hat z^i, \hat z^j]; \varphi) \\
#   & + (1 - y^{i,j}) \log \big(1 - h([\hat z^i, \hat z^j]; \varphi)\big) \Big]. \tag{2}
# \end{align*}
#
# `ria_core.method.losses.relation_loss(logits, same, w=None)` computes it from the $B \times B$
# matrix of head logits ($h = \mathrm{sigmoid}(\text{logit})$) and the boolean matrix `same`
# $= y$, over the pairs $i \ne j$ (a context paired with itself says nothing).
#
# A toy batch: 6 trajectories, 3 contexts each, from two environments (trajectories 0-2 and
# 3-5). A head that gives every pair the probability 0.5 (all logits 0) pays
# $\log 2 \approx 0.693$ per pair. But a head that has learned nothing about the contexts can do
# better: knowing only the share $p$ of positive pairs (here 2 of every context's 17 partners)
# and saying $p$ to every pair, it pays the **base rate**
# $H(p) = -p \log p - (1 - p) \log(1 - p)$, the least loss of any constant head. That, not
# $\log 2$, is the line a relation loss must get below to show that the head tells pairs apart;
# the two coincide only when half the pairs are positive. A head that recognises trajectories
# pays much less than either.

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
# Eq. 2 pulls together contexts of one trajectory and pushes apart *all* others, including
# trajectories of the same environment (here, trajectory 0 and trajectory 1). That is the
# problem the intervention solves.
#
# ## The intervention version (eq. 6) and its soft target
#
# The ACDE of eq. 5 gives a distance $d^{i,j}$ between contexts, turned into a similarity
# $w^{i,j} = \exp(-d^{i,j} / \beta) \in (0, 1]$ (after normalising $d$ by its batch spread).
# Eq. 6 lets similar contexts of *different* trajectories count partly as positives:
#
# \begin{align*}
# \mathcal{L}^{i\text{-}relation}_{\varphi, \phi}
#   &= -\frac{1}{B(B-1)} \sum_{i=1}^{B} \sum_{j=1}^{B} \Big[ \\
#   &\qquad \big[y^{i,j} + (1 - y^{i,j})\, w^{i,j}\big] \log h([\hat z^i, \hat z^j]; \varphi) \\
#   &\qquad + (1 - y^{i,j})(1 - w^{i,j}) \log \big(1 - h([\hat z^i, \hat z^j]; \varphi)\big)
#     \Big]. \tag{6}
# \end{align*}
#
# Write $t^{i,j} = y^{i,j} + (1 - y^{i,j})\, w^{i,j}$. Then
# $1 - t^{i,j} = (1 - y^{i,j}) - (1 - y^{i,j}) w^{i,j} = (1 - y^{i,j})(1 - w^{i,j})$, which is
# exactly the weight of the second term. **Eq. 6 is eq. 2 with the hard label $y$ replaced by
# the soft target $t$**: same-trajectory pairs keep target 1, other pairs get target $w$.
# `relation_loss(logits, same, w)` implements it that way.
#
# Below, the contexts of the toy batch are simulated ($\hat z$ = the environment's $Z$ plus a
# trajectory-specific offset, the "redundant information", plus noise), the ACDE is computed
# on the true mechanism of chapter 2's SCM, and `similarity_weights` turns it into $w$. Pairs
# from the same environment get high $w$ even across trajectories.

# %%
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
# $-[t \log h + (1 - t) \log(1 - h)]$, whose derivative $-t/h + (1 - t)/(1 - h)$ vanishes at
# $h = t$. So the best head *predicts the similarity*: $h \to 1$ for same-trajectory pairs,
# $h \to w$ for the others. The curves below are `relation_loss` on a two-context batch whose
# only pairs are negatives with target $t$: each is minimal at $h = t$. The dotted line of each
# colour is that least value, the loss at $h = t$, which is $H(t)$: a soft target keeps a loss
# above 0 even for a head that predicts it exactly, so an eq. 6 loss is read against its base
# rate and its floor, not against 0 or $\log 2$ (chapter 5 draws the base rate beside the training
# curves).

# %%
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
# The paper's appendix reads eq. 2 through mutual information. Let a Bernoulli variable $C$
# say whether a pair $(x, y)$ was drawn from the joint $P_{XY}$ ($C = 1$) or from the product of
# the marginals $P_X P_Y$ ($C = 0$). Then $p(x, y) = p(x, y \mid C = 1)$ and
# $p(x) p(y) = p(x, y \mid C = 0)$, and Bayes' rule gives
#
# $$
# \begin{aligned}
# I(X; Y) &= \mathbb{E}_{P_{XY}}\Big[\log \frac{p(x, y)}{p(x) p(y)}\Big]
#   = \mathbb{E}_{P_{XY}}\Big[\log \frac{p(x, y \mid C = 1)}{p(x, y \mid C = 0)}\Big] \\
#   &= \mathbb{E}_{P_{XY}}\Big[\log \frac{p(C = 0)\, p(C = 1 \mid x, y)}
#       {p(C = 1)\, p(C = 0 \mid x, y)}\Big].
# \end{aligned}
# $$
#
# The prior ratio $p(C=0)/p(C=1) = r$ is the number of product pairs per joint pair used in
# training. The posterior ratio $p(C = 1 \mid x, y) / p(C = 0 \mid x, y)$ is what a classifier
# $h$ trained with the binary cross-entropy learns: its logit. So, over $n_{\mathrm{joint}}$
# held-out joint pairs,
#
# $$
# \hat I(X; Y) = \frac{1}{n_{\mathrm{joint}}} \sum_{l=1}^{n_{\mathrm{joint}}}
#   \Big[\log r + \operatorname{logit} h(x_l, y_l)\Big].
# $$
#
# The loss that trains $h$ is the relation loss, with $C$ as the label. In eq. 2 the
# "joint" pairs are two contexts of one trajectory and the "product" pairs are contexts of two
# different trajectories: minimising eq. 2 fits the density ratio between them, and training
# the encoder to make that classification easy maximises (an estimate of) the mutual
# information between contexts of one trajectory, i.e. keeps what a trajectory's windows share.
#
# `ria_core.teaching.mi.classifier_mi` implements the estimator: it splits the pairs into training
# and held-out parts, draws fresh product pairs $(x_i, y_{\pi(i)})$ with random permutations $\pi$
# each epoch, fits $h$ by full-batch Adam on the BCE, and averages $\log r + \text{logit}$ over
# the held-out joint pairs. Held-out, because on the training positives an overfitted classifier
# would report memorisation as information.

# %% [markdown]
# ## Checking the estimator on correlated Gaussians
#
# For $D$ independent pairs of standard Gaussians with correlation $\rho$ (a $D$-dimensional
# $X$ and $Y$) the MI is known:
#
# $$
# I(X; Y) = -\frac{D}{2} \log(1 - \rho^2).
# $$
#
# `gaussian_mi` computes it and `sample_correlated_gaussians` draws the data. We compare the
# heads of the classifier: an MLP on $[x, y]$ (`"mlp"`); the paper's relational head, one linear
# layer on $[x, y]$ (`"concat"`); and, at book scale only (the smoke build leaves it out to save
# time), the library's distance-based head
# $b - \operatorname{softplus}(s) \lVert P x - P y \rVert^2$ (`"symmetric"`).

# %%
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
# The MLP head follows the truth (the table gives the numbers). The `"concat"` head stays at
# zero: its logit is $u(x) + v(y)$, a sum of a function of $x$ and a function of $y$, and the
# log density ratio of dependent variables is never of that form (for Gaussians it contains the
# product $x y$). An additive head cannot tell joint pairs from product pairs at all, whatever
# the data. The distance head, drawn in the book build's figure and table only, sits in
# between: it can express "close means together", but not the full quadratic log-ratio (it
# sees $x - y$ alone), so it finds some of the dependence and underestimates it. The capacity
# of $h$ bounds what the relation loss can measure.
#
# `classifier_mi_details` also reports diagnostics. `ratio_mean` estimates
# $\mathbb{E}_{P_X P_Y}[e^{f}]$ for the learned log ratio $f = \log r + \text{logit}$, which is
# 1 for the true ratio; `mi_dv` is the Donsker-Varadhan value {cite:p}`donsker1983asymptotic`
# $\mathbb{E}_{P_{XY}}[f] - \log \mathbb{E}_{P_X P_Y}[e^f]$ of the same critic, which (with
# exact expectations) is a lower bound on the MI for any $f$ and equals it for the true ratio.

# %%
x, y_ = sample_correlated_gaussians(N_PAIRS, 0.8, 1, rng)
res = classifier_mi_details(x, y_, epochs=EPOCHS, seed=2)
print(f"truth {gaussian_mi(0.8):.3f}")
for field, value in vars(res).items():
    print(f"{field:17s} {value:.3f}")

# %% tags=["remove-cell"]
# The sentence below: at rho = 0.8 the estimate and the DV value are close to the truth, and
# the learned ratio is calibrated (ratio_mean near 1).
assert abs(res.mi - gaussian_mi(0.8)) < 0.1, res
assert abs(res.mi_dv - gaussian_mi(0.8)) < 0.1, res
assert abs(res.ratio_mean - 1) < 0.2, res

# %% [markdown]
# Here, at $\rho = 0.8$ and $D = 1$, the estimate and the DV value are both within 0.1 nats of
# the truth, and `ratio_mean` is close to 1: a calibrated critic.
#
# ## Where the estimator is biased
#
# The estimator is consistent (exact for the Bayes-optimal classifier) but not a bound, and
# with finite data it errs in known ways:
#
# - **Too little capacity or training** underestimates (the `"concat"` head is the extreme).
# - **Overfitting** makes the classifier overconfident; evaluating on held-out pairs removes
#   the optimistic bias on the training set, but a miscalibrated ratio can still err either
#   way. `ratio_mean` far from 1 is the warning sign.
# - **Large MI** is the hard case {cite:p}`mcallester2020formal`: joint pairs lie where product
#   pairs are exponentially rare (about $e^{-I}$ of them), so the classifier sees few informative
#   negatives. Below, with $\rho = 0.9$ and a growing number of dimensions $D$, the estimate follows
#   the truth at $D = 1$ and falls far behind it at the largest $D$; in between it may err
#   either way, and `ratio_mean` ends far above 1, not necessarily rising steadily on the way.
#   The DV value, which needs the average of $e^f$ over product pairs (dominated by rare,
#   huge terms), falls even further short there (the table below the figure gives the numbers). More
#   samples and more negatives per positive (`n_neg_ratio`) push the limit out.

# %%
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
axes[1].set(xlabel="dimension $D$", ylabel="ratio_mean", title="calibration check (1 is ideal)")
fig.tight_layout()
plt.show()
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
dim_truth = dim_table["truth"].to_numpy()
# First follows the truth (D = 1), then falls behind (largest D); ratio_mean ends far above 1.
assert abs(dim_est[0] - dim_truth[0]) < 0.1 + 0.15 * dim_truth[0], dim_table
assert dim_est[-1] < 0.8 * dim_truth[-1], dim_table
assert dim_ratio[-1] > 1.5 and dim_ratio[-1] > 1.5 * dim_ratio[0], dim_table
# The DV value falls short of the truth at the largest D, by more than the estimate.
assert dim_dv[-1] < dim_est[-1], dim_table

# %% [markdown]
# ## Exercises
#
# ### Exercise 1: eq. 6 term by term
#
# For the toy batch above (`same`, `w`) and the random logits below, write eq. 6 directly with
# `torch.log` and `torch.sigmoid`: sum both terms over the pairs $i \ne j$ and divide by
# $B(B-1)$. Store the value (a float) in `answer_1`; it is compared with `relation_loss`.

# %%
logits_ex = torch.randn(n_ctx, n_ctx, generator=torch.Generator().manual_seed(0))
answer_1 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    h_ex = torch.sigmoid(logits_ex)
    y_ex = same.float()
    w_ex = w.float()
    target = y_ex + (1 - y_ex) * w_ex  # the soft target t; its complement is (1 - y)(1 - w)
    terms = target * torch.log(h_ex) + (1 - target) * torch.log(1 - h_ex)
    off_diagonal = ~torch.eye(n_ctx, dtype=torch.bool)
    answer_1 = float(-terms[off_diagonal].sum() / (n_ctx * (n_ctx - 1)))

# %%
expected_1 = float(relation_loss(logits_ex, same, w.float()))
hint_1 = "only the pairs i != j, summed, divided by B(B-1), with a minus sign"
if check("answer_1", answer_1, expected_1, tol=1e-4, hint=hint_1):
    print(f"eq. 6 = {answer_1:.4f}")

# %% [markdown]
# ### Exercise 2: what the head should output
#
# A pair from two different trajectories has similarity $w = 0.3$. Which head output $h$
# minimises its eq. 6 loss? Find it numerically (for example with `relation_loss` on a grid, as
# in the figure) or by calculus, and store it in `answer_2`.

# %%
answer_2 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    # y = 0, so t = w: the BCE with target t is minimal at h = t.
    answer_2 = 0.3

# %%
if check("answer_2", answer_2, 0.3, tol=0.01, hint="not the minimiser: compute t first"):
    print("h* = t = y + (1 - y) w = 0.3")

# %% [markdown]
# ### Exercise 3: the prior ratio hidden in eq. 2
#
# Read as an MI estimator, eq. 2 has a class prior $r = p(C = 0) / p(C = 1)$: negative pairs
# per positive pair. Compute it for the toy batch from the `same` matrix (pairs $i \ne j$ only)
# and store it in `answer_3`. How does it grow with the number of trajectories per batch?

# %%
answer_3 = None  # your code here

# %% tags=["hide-cell"]
# Solution (runs only with RIA_SOLUTIONS=1, as in CI and the book build)
if solutions_enabled():
    off_diagonal = ~torch.eye(n_ctx, dtype=torch.bool)
    answer_3 = float((~same & off_diagonal).sum() / (same & off_diagonal).sum())
    # T trajectories of n_seg contexts: r = (B - n_seg) / (n_seg - 1) = n_seg (T - 1) / (n_seg - 1).

# %%
expected_3 = (n_ctx - PER_TRAJ) / (PER_TRAJ - 1)
if check("answer_3", answer_3, expected_3, hint="count only the pairs i != j"):
    print(f"r = {answer_3} negatives per positive, log r = {np.log(answer_3):.3f}")

# %% [markdown]
# ## The relational head as that classifier
#
# The relational head of RIA is trained exactly like the classifier of this chapter: its
# "joint" pairs are two contexts $\hat z^i, \hat z^j$ from the same trajectory, its "product"
# pairs are contexts from different trajectories, and its loss is the BCE of eq. 2 (or eq. 6,
# where the soft target moves same-environment pairs towards the joint side). So the lesson of
# the Gaussians carries over: what the relation loss can teach depends on what the head can
# express. And the head matters twice here, because the encoder learns from the relation loss
# only through the head: if the head cannot use a difference between contexts, the loss gives
# the encoder no reason to make one.
#
# ### What an additive head cannot say
#
# The paper's head is one linear layer on $[\hat z^i, \hat z^j]$. Split its weight into the
# half that multiplies $\hat z^i$ and the half that multiplies $\hat z^j$: the logit is
#
# $$
# \operatorname{logit}(\hat z^i, \hat z^j) = u(\hat z^i) + v(\hat z^j) + c,
# \qquad u(z) = w_1^\top z, \quad v(z) = w_2^\top z,
# $$
#
# the additive form that saw no dependence in the Gaussians above. For any two contexts $a$
# and $b$,
#
# $$
# \operatorname{logit}(a, a) + \operatorname{logit}(b, b) = u(a) + v(a) + u(b) + v(b)
#   = \operatorname{logit}(a, b) + \operatorname{logit}(b, a).
# $$
#
# The two "same" pairs and the two "different" pairs always have the same total score, so if
# both same pairs score above some threshold, at least one different pair does too. The head
# cannot express "close means same"; it can only rank contexts along one direction. When every
# context has as many positives as every other (a batch takes the same number of windows from
# each trajectory), no direction helps, and the best additive head predicts the *base rate*,
# the share of positive pairs, for every pair. At that optimum the loss no longer changes with
# $\hat z$: the relation loss leaves the encoder with no gradient.
#
# `ria_core` also has a head that can express similarity,
# $\operatorname{logit} = b - \operatorname{softplus}(s)\,\lVert P \hat z^i - P \hat z^j \rVert^2$
# (`SymmetricRelationalHead`, used by the methods whose name ends in `_symmetric`). We compare
# the two on fixed contexts, no trained model needed: 4 clusters of 8 contexts in 10
# dimensions that overlap a little, the label "same cluster". Only the head's own parameters
# are fitted, to the optimum of eq. 2; then we measure the loss, against the base-rate loss of
# a constant prediction, the pair AUROC of the head (0.5 is chance), and the size of the
# gradient of the loss with respect to the contexts. The same measurement is a test of the
# library, `tests/test_head_gradient.py`.

# %%
import math
from pathlib import Path

from IPython.display import Markdown, display

N_CLUSTERS, PER_CLUSTER, Z_DIM = 4, 8, 10
gen = torch.Generator().manual_seed(0)
centres = torch.randn(N_CLUSTERS, Z_DIM, generator=gen)
cluster = torch.arange(N_CLUSTERS).repeat_interleave(PER_CLUSTER)
z_fixed = centres[cluster] + torch.randn(len(cluster), Z_DIM, generator=gen)
same_cluster = cluster[:, None] == cluster[None, :]
n_fixed = len(cluster)
p_pos = (PER_CLUSTER - 1) / (n_fixed - 1)  # share of positive pairs i != j
base_logits = torch.full((n_fixed, n_fixed), math.log(p_pos / (1 - p_pos)))
base_rate_loss = float(relation_loss(base_logits, same_cluster))


def fit_head_and_measure(kind, steps=1500):
    """Fit a fresh head of ``kind`` to eq. 2 on the fixed contexts (the contexts stay fixed),
    then return its loss, its pair AUROC and the norm of the loss's gradient to the contexts."""
    torch.manual_seed(0)
    head = make_relational_head(kind, Z_DIM)
    opt = torch.optim.Adam(head.parameters(), lr=0.02)
    for _ in range(steps):
        opt.zero_grad()
        relation_loss(head(z_fixed), same_cluster).backward()
        opt.step()
    z = z_fixed.clone().requires_grad_(True)
    loss = relation_loss(head(z), same_cluster)
    (grad_z,) = torch.autograd.grad(loss, z)
    return {
        "loss": loss.item(),
        "base-rate loss": base_rate_loss,
        "pair AUROC": pair_auroc(head(z_fixed).detach().numpy(), same_cluster.numpy()),
        "gradient norm to z": grad_z.norm().item(),
    }


head_fit = pd.DataFrame({kind: fit_head_and_measure(kind) for kind in ("concat", "symmetric")}).T
head_fit.style.format("{:.3g}")

# %% tags=["remove-cell"]
concat_fit, symmetric_fit = head_fit.loc["concat"], head_fit.loc["symmetric"]
assert abs(concat_fit["loss"] - base_rate_loss) < 1e-3, concat_fit
assert abs(concat_fit["pair AUROC"] - 0.5) < 0.1, concat_fit
assert concat_fit["gradient norm to z"] < 1e-4, concat_fit
assert symmetric_fit["loss"] < 0.5 * base_rate_loss, symmetric_fit
assert symmetric_fit["pair AUROC"] > 0.95, symmetric_fit
assert symmetric_fit["gradient norm to z"] > 1e-2, symmetric_fit

# %% [markdown]
# The concat head ends at the base-rate loss, with a pair AUROC at chance, and the gradient it
# leaves for the contexts is practically zero: however the encoder moved the contexts, this
# loss would not notice. The symmetric head separates the pairs (AUROC near 1,
# loss well below the base rate) and keeps a clear gradient, which points towards tighter
# clusters (the test checks that a step along it makes them tighter).
#
# ### The heads of the trained pendulum models
#
# Now the heads of trained pendulum models (the cached runs that chapters 5-7 use): `ria` and
# `no_intervention` with the paper's head, and `ria_symmetric`, which is `ria` with the
# symmetric head. We evaluate each head on contexts from fresh episodes (never seen in
# training) and report, for three kinds of pairs, the mean logit, then the head's pair AUROC
# for same-environment pairs (including pairs of one trajectory, as in chapter 7's analysis).
#
# We also read the MI estimate off the logits, as this chapter did for the Gaussians. The head
# was trained on batches of $B$ = `batch_size` samples with $n_{\mathrm{seg}}$ =
# `segments_per_trajectory` from each trajectory, so each sample had $n_{\mathrm{seg}} - 1$
# positives and $B - n_{\mathrm{seg}}$ negatives: the prior ratio is
# $r = (B - n_{\mathrm{seg}})/(n_{\mathrm{seg}} - 1)$, and the estimate is $\log r$ plus the
# mean logit over same-trajectory pairs. As a control, the same formula over pairs of
# *different* environments, whose contexts share nothing: a head that has learned anything
# scores joint pairs above product pairs, so the estimate must exceed the control. (For `ria`
# and `ria_symmetric` eq. 6 also moved same-environment pairs towards the positive side, so
# even a good head's estimate is not a clean MI between windows of one trajectory.)

# %%
LIVE_METHODS = ("ria", "no_intervention", "ria_symmetric")
rows, balanced = [], []
for method in LIVE_METHODS:
    cfg = Config.for_scale(method=method)
    result, _ = cached_run(cfg, evaluate=False, progress=False)
    ctx = collect_contexts(result, "train", episodes_per_setting=2, seed=1)
    with torch.no_grad():
        head_logits = result.model.head.pairwise_logits(torch.as_tensor(ctx.Z)).numpy()
    # One trajectory; one setting but two trajectories; two settings (self-pairs in none).
    same_traj, same_env, different = pair_masks(ctx.traj_ids, ctx.labels).values()
    same_env_all = ~different  # same setting, including pairs of one trajectory
    # Does every context have as many partners of each kind as every other?
    balanced.append(all(len(set(mask.sum(1))) == 1 for mask in (same_traj, same_env, different)))
    n_seg, B = cfg.segments_per_trajectory, cfg.batch_size
    prior_ratio = (B - n_seg) / (n_seg - 1)
    rows.append(
        {
            "method": method,
            "head": type(result.model.head).__name__.removesuffix("RelationalHead").lower(),
            "gradient steps": int(sum(epoch["steps"] for epoch in result.losses)),
            "mean logit, same trajectory": head_logits[same_traj].mean(),
            "mean logit, same env, other trajectory": head_logits[same_env].mean(),
            "mean logit, different env": head_logits[different].mean(),
            "pair AUROC, same env": pair_auroc(head_logits, same_env_all),
            "MI estimate (nats)": mi_from_logits(head_logits[same_traj], prior_ratio),
            "control: different env": mi_from_logits(head_logits[different], prior_ratio),
        }
    )
live_heads = pd.DataFrame(rows).set_index("method")
live_heads.round(3).T  # one column per method

# %%
logit_columns = [c for c in live_heads if c.startswith("mean logit")]
notes = []
for method, row in live_heads.iterrows():
    logits_by_kind = row[logit_columns].to_numpy(dtype=float)
    estimate, control = row["MI estimate (nats)"], row["control: different env"]
    auroc = row["pair AUROC, same env"]
    if np.ptp(logits_by_kind) < 1e-3:
        notes.append(
            f"- `{method}` ({row['head']} head): all three kinds of pairs get the same mean "
            f"logit, {logits_by_kind[0]:.3f}, and the pair AUROC is {auroc:.2f}. "
            f"The estimate, {estimate:.2f} nats, equals the control ({control:.2f}): the formula "
            "returns the same number over pairs of one trajectory and over pairs of different "
            "environments. It is the head's offset, not information: read off this head, the MI "
            "estimate is not meaningful."
        )
    else:
        notes.append(
            f"- `{method}` ({row['head']} head): the mean logits differ by kind of pair "
            f"({', '.join(f'{x:.2f}' for x in logits_by_kind)}), the pair AUROC is "
            f"{auroc:.2f}, and the estimate, {estimate:.2f} nats, is "
            f"{'above' if estimate > control else 'not above'} the control ({control:.2f})."
        )
display(Markdown("\n".join(notes)))

# %% tags=["remove-cell"]
assert all(balanced), balanced
for method, row in live_heads.iterrows():
    if row["head"] == "concat":
        assert np.ptp(row[logit_columns].to_numpy(dtype=float)) < 1e-3, (method, row)
        assert abs(row["MI estimate (nats)"] - row["control: different env"]) < 1e-3, row

# %% [markdown]
# For the paper's head the three mean logits are equal at every scale and after any amount of
# training, and this is the additive form at work, not chance. `collect_contexts` takes the
# same number of windows from every episode and the same number of episodes from every
# setting, so every context has as many partners of each kind as every other. The mean of
# $u(\hat z^i) + v(\hat z^j) + c$ over such a set of pairs is $\bar u + \bar v + c$, whichever
# kind of pair it is. The mean logit cannot tell the kinds apart, and the MI estimate built on
# it is the same number for joint and for product pairs. Whether the head sits at the base
# rate or not, its mean logits do not measure the dependence between contexts. The pair AUROC,
# which looks at each pair rather than at the means, is the honest summary of what the head
# separates.
#
# ### The same heads in the stored study runs
#
# Would more training help the paper's head? The stored `study` runs of chapter 8 were trained
# with the study scale's budget (the printout below compares their gradient steps with those
# of the live models above) and analysed the same way: each run's `analysis.json` holds the
# head's pair AUROC for same-environment pairs (`head_auroc`). Below, the mean and standard
# deviation over the stored seeds, for each method with the paper's head next to its
# `_symmetric` twin, where both are stored.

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

# %%
lines = []
for base, sym in twins:
    b_row, s_row = stored_heads.loc[base], stored_heads.loc[sym]
    lines.append(
        f"- `{base}`: {b_row['mean']:.2f} ± {b_row['std']:.2f} with the paper's head "
        f"({int(b_row['seeds'])} seeds), {s_row['mean']:.2f} ± {s_row['std']:.2f} with the "
        f"symmetric head (`{sym}`, {int(s_row['seeds'])} seeds)."
    )
display(Markdown("\n".join(lines)))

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
# The study's budget does not rescue the paper's head: in the study runs the head of `ria` stays
# much closer to chance than the head of `ria_symmetric`, which learned to score most
# same-environment pairs above the others. What this does to the contexts themselves (their
# clustering, their prediction error) is measured in chapter 8.


# %% [markdown]
# ## Summary
#
# - The relation loss (eq. 2) is a binary cross-entropy over all ordered pairs of contexts in a
#   batch, with "same trajectory" as the label.
# - Its intervention version (eq. 6) is the same BCE with the soft target
#   $t = y + (1 - y)\,w$; the optimal head outputs $h = t$, i.e. it predicts the causal-effect
#   similarity $w$ for pairs of different trajectories.
# - A classifier of joint versus product pairs, trained with this BCE, estimates mutual
#   information: $\hat I = \mathbb{E}_{\text{joint}}[\log r + \text{logit}]$. On correlated
#   Gaussians an MLP head recovers the MI closely; an additive head (the paper's linear head on
#   $[x, y]$) cannot see any dependence.
# - The paper's relational head is additive, $u(\hat z^i) + v(\hat z^j) + c$, so
#   $\operatorname{logit}(a, a) + \operatorname{logit}(b, b) = \operatorname{logit}(a, b) +
#   \operatorname{logit}(b, a)$: it cannot express similarity. On balanced clustered contexts its
#   optimum is the base rate, where the relation loss gives the contexts no gradient; the
#   symmetric head separates the pairs and keeps a gradient. An MI estimate read off the
#   additive head's logits is its offset, not a measurement; its pair AUROC is the honest
#   summary, and in the stored study runs it stays far below the symmetric head's.
# - The estimate is biased when the head is too weak, when it is miscalibrated, and when the MI
#   is large compared with what the negatives can reveal.
#
# ## References
#
# - {cite:t}`guo2022relational`: Sections 3.3-3.4 and the appendix "Connection between
#   Relation Loss and Mutual Information".
# - {cite:t}`tsai2020neural`: the probabilistic-classifier estimator.
# - {cite:t}`patacchiola2020self`: the relational head and its loss.
# - {cite:t}`donsker1983asymptotic`: the DV representation.
# - {cite:t}`mcallester2020formal`: why large MI is hard to estimate from samples.
