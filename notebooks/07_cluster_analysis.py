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
# # Cluster analysis: do the contexts find the environments?
#
# A good context $\hat z$ is the same for every history of one environment, and differs
# between environments. This chapter tests that on trained models, the way the paper does:
# k-means scores against the true environment, PCA and t-SNE pictures, and the similarity $w$
# to an anchor. Then it goes further, with probes against the true mass and length, which the
# paper had but did not use.

# %% tags=["hide-input"]
# %matplotlib inline
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import HTML, display

from ria_core import (
    METHODS,
    Config,
    analysis_settings,
    anchor_label,
    cached_run,
    chapter_card,
    check,
    check_form,
    cluster_scores,
    clustering_table,
    collect_contexts,
    context_distances,
    context_explorer,
    current_scale,
    distance_rank_correlation,
    figure_html,
    get_family,
    head_scores,
    kmeans_solutions,
    knn_accuracy,
    load_estimates,
    load_results,
    pair_auroc,
    paper,
    plot_embedding_grid,
    plot_pair_scores,
    plot_scores_bar,
    plot_similarity_boxes,
    probe_r2,
    similarity_weights,
    solutions_enabled,
    variance_decomposition,
)

SCALE = current_scale()
# Every method that learns a context z_hat, in the order of the paper's tables. A method that
# is not (yet) in ria_core.method.methods is skipped, so adding one to the analysis is one edit
# here.
CANDIDATES = ["cadm", "tmcl", "no_intervention", "ria", "ria_symmetric", "true_label"]
ANALYSED = [m for m in CANDIDATES if m in METHODS and METHODS[m].uses_context]
# Contexts per episode: fewer in the smoke test, where t-SNE would otherwise dominate the time.
STEPS_PER_EPISODE = 8 if SCALE == "smoke" else 20
SEED = 0
print("scale:", SCALE, "| methods analysed:", ", ".join(ANALYSED))

# %% tags=["remove-input"]
chapter_card("07_cluster_analysis")

# %% [markdown]
# **Core:** "The question", the two pictures, "k-means scores" and "Similarity to an anchor".
# On a first reading, skip "A measure that does not flip", the relational head, the probes and
# the collapsed boxes.
#
# **You will learn**
#
# - how the paper judges a context encoder: k-means scores, PCA and t-SNE pictures, and box
#   plots of the similarity $w$ to an anchor;
# - what the five clustering scores measure, and why the paper's homogeneity column cannot be
#   right;
# - how to probe $\hat z$ against the ground truth: a linear read-out of the true parameters,
#   and the share of $\hat z$'s variance that the environment explains;
# - how far our book-scale models are from the paper's numbers, and why.
#
# **You need** the encoder $g$, the ACDE of eq. 5 and the relation losses of eqs. 2 and 6
# (chapters 3 and 4), and the idea of k-means. The symbols are those of the notation page.

# %% [markdown]
# ## The question: one cluster per environment
#
# The encoder $g$ turns the last $k$ transitions $\tau_{t-k:t-1}$ of an episode into a context
# $\hat z = g(\tau_{t-k:t-1}; \phi)$. The dynamics model predicts with it (eq. 1). The true
# factor $Z$ is fixed within an environment, so a good $\hat z$ should be too. Contexts from
# one environment should lie close together, and contexts from different environments apart.
#
# A model trained only on prediction (CaDM, {cite:p}`lee2020context`) or with trajectory
# labels (eq. 2, "no intervention") lets $\hat z$ also encode the states and actions of the
# history window. The paper calls this *redundant information*. RIA pulls together contexts
# $\hat z^i, \hat z^j$ with a small average controlled direct effect over $n_{\mathrm{acde}}$
# states $(s^n, a^n)$:
#
# $$
# \mathrm{ACDE}_{\hat z^i, \hat z^j} = \frac{1}{n_{\mathrm{acde}}} \sum_{n=1}^{n_{\mathrm{acde}}}
#   \big| \mathrm{CDE}_{\hat z^i, \hat z^j}(s^n, a^n) \big|.
# \tag{5}
# $$
#
# The ACDE becomes the distance $d^{i,j}$ and the similarity $w^{i,j} = \exp(-d^{i,j} / \beta)$
# that weights the intervention relation loss (eq. 6). This chapter measures whether that
# worked.
#
# ## The trained models
#
# Every chapter shares the same trained models through `cached_run`: the preset of the current
# scale, seed 0. The first chapter of a build that asks for a model trains it; the others
# reload it.

# %% tags=["hide-cell"]
results = {}
for method in ANALYSED:
    start = time.perf_counter()
    results[method], _ = cached_run(Config.for_scale(method=method), evaluate=False, progress=False)
    print(f"{method:16s} ready in {time.perf_counter() - start:6.1f} s")
cfg = results["ria"].config

# %% [markdown]
# ## Which settings are analysed
#
# The paper clusters $\hat z$ "from different environments" but never says which ones, or how
# many contexts per episode. We make the choice explicit with `analysis_settings`: five
# training settings spread over the training list, and the first setting of each of the four
# test groups. These include the two test masses the paper's captions mention (0.5 and 1.3).

# %%
spec = get_family(cfg.env)
chosen = analysis_settings(cfg.env)
for split in ("train", "test"):
    for i in chosen[split]:
        print(f"{split:5s} setting {i:3d}: {spec.settings(split)[i]}")

# %% [markdown]
# `collect_contexts` rolls out two episodes per setting with uniformly random actions. Every
# method is probed on the *same* data: same seed, same settings, same actions. It encodes the
# history window at evenly spaced steps of each episode. Test labels are offset by the number
# of training settings, so the two splits never share a label.

# %%
contexts = {
    m: collect_contexts(
        results[m], "both", episodes_per_setting=2, seed=SEED, steps_per_episode=STEPS_PER_EPISODE
    )
    for m in ANALYSED
}
first = contexts[ANALYSED[0]]
print(f"{len(first)} contexts of dimension {first.Z.shape[1]} per method, from", end=" ")
print(f"{len(first.names)} settings and {len(np.unique(first.traj_ids))} episodes")
assert all(np.array_equal(c.labels, first.labels) for c in contexts.values())

# %% [markdown]
# ## Pictures: PCA and t-SNE of $\hat z$
#
# The paper's Figure 1 and its appendix show 2-D projections of $\hat z$ coloured by
# environment. {numref}`fig-ch7-pca` does the same, one panel per method: dots are training
# settings, crosses test settings.
#
# Each PCA is fitted on the **training settings' contexts only**. The reason is one test
# setting far outside the training range (m = 1.6, l = 0.2). Its torque gain, 46.9, is 6.6
# times the largest in training (chapter 1). A PCA of all contexts would spend its first axis
# on that setting and squeeze everything else into a blob.
#
# :::{admonition} How the frame is drawn
# :class: dropdown
# The axis labels give the share of the *training* contexts' variance each axis keeps. The
# frame is drawn around the training contexts with a margin, and the test contexts are
# projected onto the same axes. Those beyond the frame are drawn hollow on its edge, and a
# note in the panel counts them and names their settings. The interactive map further down
# opens on the same frame; double-click it to zoom out to every context.
# :::

# %% tags=["remove-cell"]
if cfg.env == "pendulum":  # the torque gain b = 3 / (m l^2) of chapter 1
    _gain = {i: 3 / (p["mass"] * p["length"] ** 2) for i, p in enumerate(spec.settings("test"))}
    _far = spec.index_of({"mass": 1.6, "length": 0.2}, "test")
    _train_max = max(3 / (p["mass"] * p["length"] ** 2) for p in spec.settings("train"))
    assert round(_gain[_far], 1) == 46.9 and round(_gain[_far] / _train_max, 1) == 6.6
    assert _gain[_far] == max(_gain.values())

# %% mystnb={"figure": {"caption": "PCA of the contexts ẑ of each method, fitted on the training settings' contexts. Dots: training settings; crosses: test settings; hollow markers on the frame: test contexts beyond it.", "name": "fig-ch7-pca"}, "image": {"alt": "A grid of scatter plots, one per method, of the contexts projected on two principal axes, coloured by setting; training settings as dots, test settings as crosses."}}
short = {k: v.replace("mass=", "m=").replace("length=", "l=") for k, v in first.names.items()}
fig = plot_embedding_grid(contexts, "pca", label_names=short, seed=SEED, ncols=2)
fig.suptitle("PCA of z_hat, fitted on the training settings")
plt.show()

# %% [markdown]
# t-SNE {cite:p}`vandermaaten2008visualizing` keeps neighbourhoods, not distances
# ({numref}`fig-ch7-tsne`). So a far setting does not squeeze the others, and it is fitted on
# all contexts. The size of a t-SNE cluster, and the gaps between clusters, mean little.

# %% mystnb={"figure": {"caption": "t-SNE of the contexts ẑ of each method, fitted on all contexts. Dots: training settings; crosses: test settings. Only the neighbourhoods are meaningful, not the sizes of or gaps between clusters.", "name": "fig-ch7-tsne"}, "image": {"alt": "A grid of t-SNE scatter plots, one per method, of the contexts coloured by setting; training settings as dots, test settings as crosses."}}
fig = plot_embedding_grid(contexts, "tsne", label_names=short, seed=SEED, train_view=False, ncols=2)
fig.suptitle("t-SNE of z_hat")
plt.show()

# %% [markdown]
# ### Explore the contexts yourself
#
# The same PCA as an interactive figure. Pick the method in the menu. Hover over a point to see
# its setting, the true mass and length, and the episode it came from. Zoom with the mouse;
# click a setting in the legend to hide it. It opens on the frame of the panels above;
# double-click it to see every context. It works offline.

# %%
explorer = context_explorer(contexts, "pca", seed=SEED)
display(HTML(figure_html(explorer)))

# %% tags=["remove-cell"]
# The map opens on the training contexts' frame, for every method of its menu.
_settings = np.unique(first.labels)
_test = [bool(first.is_test[first.labels == u][0]) for u in _settings]
_menu = explorer.layout.updatemenus
_views = [b.args[1] for b in _menu[0].buttons] if _menu else [explorer.layout.to_plotly_json()]
for _k, _view in enumerate(_views):
    if "xaxis.range" in _view:
        _xr, _yr = _view["xaxis.range"], _view["yaxis.range"]
    else:
        _xr, _yr = _view["xaxis"]["range"], _view["yaxis"]["range"]
    _traces = explorer.data[_k * len(_settings) : (_k + 1) * len(_settings)]
    for _trace, _is_test in zip(_traces, _test, strict=True):
        if not _is_test:
            assert all(_xr[0] <= x <= _xr[1] for x in _trace.x), _k
            assert all(_yr[0] <= y <= _yr[1] for y in _trace.y), _k

# %% [markdown]
# ## k-means scores: the paper's table
#
# The paper's appendix runs {term}`k-means` on $\hat z$ and predicts each context's environment
# from its cluster. It scores the prediction with scikit-learn's metrics. `cluster_scores` asks
# k-means for as many clusters as settings and reports:
#
# - **homogeneity**: each cluster holds contexts of a single environment (1 = pure clusters);
# - **completeness**: all contexts of one environment fall in a single cluster;
# - **v-measure**: their harmonic mean, $v = 2hc / (h + c)$ {cite:p}`rosenberg2007vmeasure`;
# - **ARI** (adjusted Rand index, {cite:p}`hubert1985comparing`) and **AMI** (adjusted mutual
#   information, {cite:p}`vinh2010information`): agreement between clusters and environments,
#   corrected for chance (about 0 for a random clustering, 1 for a perfect one).
#
# `ria_core.paper.METHOD_NAMES` maps our method names to the paper's. `true_label` (the oracle
# with the true environment ids) is not in the paper's table. Methods the paper has but we did
# not analyse get a row with only the paper's numbers.

# %%
scores = {m: cluster_scores(contexts[m].Z, contexts[m].labels, seed=SEED) for m in ANALYSED}
table = clustering_table(
    {paper.METHOD_NAMES.get(m, m): row for m, row in scores.items()},
    paper=paper.CLUSTERING[cfg.env],
)
display(table)

# %% [markdown]
# The paper's homogeneity column holds only 0 or 1, which cannot be right. The v-measure is the
# harmonic mean of homogeneity and completeness. So homogeneity 0 forces a v-measure of 0, and
# homogeneity 1 with completeness $c$ forces $v = 2c / (1 + c)$. Solving $v = 2hc / (h + c)$
# for $h$ gives the homogeneity that the paper's other two columns imply:

# %% tags=["remove-cell"]
assert {row["homogeneity"] for row in paper.CLUSTERING[cfg.env].values()} <= {0.0, 1.0}
assert any(r["homogeneity"] == 0 and r["v_measure"] > 0 for r in paper.CLUSTERING[cfg.env].values())

# %%
implied = pd.DataFrame(
    {
        name: {
            "paper homogeneity": row["homogeneity"],
            "implied by v and c": row["v_measure"]
            * row["completeness"]
            / (2 * row["completeness"] - row["v_measure"]),
        }
        for name, row in paper.CLUSTERING[cfg.env].items()
    }
).T
display(implied.round(3))

# %% [markdown]
# So read the paper's homogeneity as a typo (perhaps rounded to an integer), and compare the
# other four columns. {numref}`fig-ch7-scores` shows the same five scores as bars.

# %% mystnb={"figure": {"caption": "The five k-means scores of each method's contexts, training and test settings pooled, at this build's scale.", "name": "fig-ch7-scores"}, "image": {"alt": "Grouped bar chart: for each of homogeneity, completeness, v-measure, ARI and AMI, one bar per method, between 0 and 1."}}
fig = plot_scores_bar(scores, title=f"k-means on z_hat, {cfg.env}, {SCALE} scale")
plt.show()

# %% [markdown]
# The table pools training and test settings, as the paper's figures do. Split apart, the
# scores say two things. Does the encoder separate the settings it was trained on? Does it
# still separate settings it never saw?

# %%
by_split = {}
for m in ANALYSED:
    c = contexts[m]
    by_split[m] = {
        f"ARI {name}": cluster_scores(c.Z[mask], c.labels[mask], seed=SEED)["ari"]
        for name, mask in (("train", ~c.is_test), ("test", c.is_test), ("both", slice(None)))
    }
display(pd.DataFrame(by_split).T.round(3))

# %% [markdown]
# ## A measure that does not flip
#
# K-means starts from random centres and keeps the best of its restarts. Several solutions can
# be almost equally good and still group the settings differently. So the ARI of one fit is
# partly a property of the fit, not of the contexts.
#
# `kmeans_solutions` runs 50 single-start fits. Beside the best one's ARI, it reports the ARI's
# range over every solution within 2% of the best inertia (the sum of squared distances to the
# centres, which K-means minimises).
#
# The **leave-one-trajectory-out k-nearest-neighbour accuracy** (`knn_accuracy`) has no such
# choice. Each context is classified by the settings of its 5 nearest contexts *from other
# episodes*. Chance is one over the number of settings. The research record's re-run of the study uses it
# as its primary measure, with the paper's K-means scores beside it.
#
# :::{admonition} Why the training ARI below can differ from the table above
# :class: dropdown
# The table above fitted K-means with 10 restarts, `cluster_scores`' default. The best of 50
# below may find another solution, so its training-settings ARI can differ a little.
# :::

# %%
measure_rows = {}
for m in ANALYSED:
    c = contexts[m]
    for name, mask in (("train", ~c.is_test), ("test", c.is_test)):
        km = kmeans_solutions(c.Z[mask], c.labels[mask], restarts=50, seed=SEED)
        measure_rows[(m, name)] = {
            "kNN accuracy": knn_accuracy(c.Z[mask], c.labels[mask], c.traj_ids[mask]),
            "chance": 1 / len(np.unique(c.labels[mask])),
            "ARI (best of 50)": km["ari"],
            "ARI, near-tie min": km["ari_min"],
            "ARI, near-tie max": km["ari_max"],
            "near ties": km["near_ties"],
        }
measures = pd.DataFrame(measure_rows).T.rename_axis(["method", "settings"])
display(measures.round(3))
_range = measures["ARI, near-tie max"] - measures["ARI, near-tie min"]
_widest = _range.idxmax()
print(
    f"Widest ARI range over near-tie solutions: {_range.max():.3f} "
    f"({_widest[0]}, {_widest[1]} settings); "
    f"kNN accuracy above chance in {(measures['kNN accuracy'] > measures['chance']).sum()} "
    f"of {len(measures)} rows."
)

# %% tags=["remove-cell"]
assert (measures["ARI, near-tie min"] <= measures["ARI (best of 50)"] + 1e-12).all()
assert (measures["ARI (best of 50)"] <= measures["ARI, near-tie max"] + 1e-12).all()
assert measures["kNN accuracy"].between(0, 1).all()

# %% [markdown]
# ## Similarity to an anchor
#
# The paper's appendix ("Similarities Visualization") takes one $\hat z^i$ from the nominal
# environment (mass 1) as an anchor. It computes the similarity $w^{i,j}$ between the anchor
# and contexts $\hat z^j$ from every environment, and draws one box per environment. The paper
# reports that the anchor's own environment stands out: its contexts are the most similar to
# the anchor.
#
# Our anchor is the first context of the training setting closest to mass 1, length 1
# (`anchor_label`). We compare it with every other context (the paper samples 200). The ACDE
# is averaged over $n_{\mathrm{acde}} = 64$ training states and all ensemble members
# (`context_distances`). `similarity_weights` divides it by its standard deviation over all
# pairs before $w = \exp(-d / \beta)$, as in training. Every method has a dynamics model, so
# $w$ is defined for all of them, even those that never trained with it.

# %%
anchor = anchor_label(first)
i_anchor = int(np.flatnonzero(first.labels == anchor)[0])  # the anchor: its first context
others = np.arange(len(first)) != i_anchor
print("anchor setting:", first.names[anchor])
distances, weights = {}, {}
for m in ANALYSED:
    distances[m] = context_distances(results[m], contexts[m].Z, seed=SEED)
    weights[m] = similarity_weights(torch.as_tensor(distances[m]), cfg.beta).numpy()

# %% [markdown]
# In each panel of {numref}`fig-ch7-similarity`, the anchor's setting is the red box. A box
# spans the middle half of the similarities, the whiskers the minimum and maximum. The solid
# line in a box is the median, the dashed line the mean.

# %% mystnb={"figure": {"caption": "Similarity w of every context to the anchor context, one box per setting and one panel per method. Red: the anchor's own setting. Solid line: median; dashed line: mean; whiskers: minimum and maximum.", "name": "fig-ch7-similarity"}, "image": {"alt": "Box plots of the similarity w to the anchor, one box per setting, in one panel per method; the anchor's setting is drawn in red."}}
ncols = min(2, len(ANALYSED))
nrows = -(-len(ANALYSED) // ncols)
fig, axes = plt.subplots(
    nrows, ncols, figsize=(4.6 * ncols, 4.4 * nrows), layout="constrained", squeeze=False
)
for ax, m in zip(axes.flat, ANALYSED, strict=False):
    c = contexts[m]
    plot_similarity_boxes(
        weights[m][i_anchor, others], c.labels[others], anchor, label_names=short, ax=ax, title=m
    )
for ax in list(axes.flat)[len(ANALYSED) :]:
    ax.set_visible(False)
plt.show()

# %%
# Which setting's contexts are, by median, the most similar to the anchor?
closest = {}
for m in ANALYSED:
    w, labels = weights[m][i_anchor, others], first.labels[others]
    medians = {label: np.median(w[labels == label]) for label in np.unique(labels)}
    closest[m] = max(medians, key=medians.get)
stands_out = [m for m in ANALYSED if closest[m] == anchor]
print("the anchor's own setting has the highest median w for:", ", ".join(stands_out) or "none")
for m in ANALYSED:
    if closest[m] != anchor:
        print(f"  {m}: the highest median w is that of {short[closest[m]]}")

# %% [markdown]
# Whether the red box stands out depends on how well the models have learned to use
# $\hat z$. The lines above say, at this build's scale, for which methods the anchor's own
# setting has the highest median similarity, and which setting wins for the others. A setting
# that wins instead is one whose contexts the model treats like the anchor's. $w$ measures
# what $f$ does with $\hat z$ (eq. 5), not the distance between the true parameters.
#
# ## The relational head on pairs (collapsed)
#
# The {term}`relational head` $h([\hat z^i, \hat z^j])$ is the classifier of eqs. 2 and 6: it
# scores whether two contexts belong together. It has never seen an environment label (except
# in the `true_label` oracle). So whether it separates same-environment pairs from
# different-environment pairs is a real test. The title of each panel of
# {numref}`fig-ch7-pairs` gives the AUROC: the probability that a random same-environment pair
# scores higher than a random different-environment pair (0.5 = chance). The two cells are
# collapsed: open them to see the figure.

# %% tags=["hide-cell"]
same_env = first.labels[:, None] == first.labels[None, :]
with_head = [m for m in ANALYSED if results[m].model.head is not None]
print("no relational head:", ", ".join(m for m in ANALYSED if m not in with_head) or "none")

# %% tags=["hide-cell"] mystnb={"figure": {"caption": "The relational head's scores of same-environment pairs against different-environment pairs, one panel per method with a head; each title gives the AUROC.", "name": "fig-ch7-pairs"}, "image": {"alt": "Overlaid histograms of the head's score for same-environment and different-environment pairs of contexts, one panel per method."}}
fig, axes = plt.subplots(
    1, len(with_head), figsize=(4.6 * len(with_head), 3.8), layout="constrained", squeeze=False
)
for ax, m in zip(axes[0], with_head, strict=True):
    plot_pair_scores(
        head_scores(results[m], contexts[m].Z), same_env, score_name="head score", ax=ax, title=m
    )
plt.show()

# %% [markdown]
# ## Probes against the ground truth
#
# Clustering scores ask whether contexts group by environment. They do not ask whether $\hat z$
# knows the *physics*: two environments can be separated yet placed in an arbitrary order. We
# know the true mass and length of every context, so three more direct measurements are
# possible (beyond the paper):
#
# - **probe R²**: a linear ridge read-out of $\log m$ and $\log l$ from $\hat z$, scored on
#   held-out *episodes* (`probe_r2` with `groups=traj_ids`). 1 is a perfect read-out, 0 no
#   better than the mean;
# - **ACDE vs parameters**: Spearman's rank correlation between the ACDE and the distance
#   between the true (log) parameters (`distance_rank_correlation`);
# - **variance shares**: `variance_decomposition` splits $\hat z$'s variance into the part the
#   environment explains, the part the episode explains within an environment, and the rest
#   within one episode. The last two are the redundant information, measured.
#
# We add the AUROC of $w$ and of the head for same- against different-environment pairs.
#
# :::{admonition} Three AUROCs of $w$ in this book
# :class: dropdown
# The book reports three AUROCs of $w$, on three questions, so they differ. Chapter 3 scores
# same-*trajectory* pairs in one training batch. This table scores same-*setting* pairs of this
# chapter's contexts (this build's models, fresh episodes). The research record scores same-setting pairs
# of the stored study's models.
# :::

# %%
rows = {}
for m in ANALYSED:
    c = contexts[m]
    r2 = probe_r2(c.Z, c.params, c.param_names, groups=c.traj_ids, seed=SEED)
    shares = variance_decomposition(c.Z, c.labels, c.traj_ids)
    scores_head = head_scores(results[m], c.Z)
    rows[m] = {
        **{f"R² {name}": value for name, value in r2.items()},
        "ACDE rank corr.": distance_rank_correlation(distances[m], c.params),
        "env share": shares["env"],
        "episode share": shares["traj"],
        "residual share": shares["residual"],
        "w AUROC": pair_auroc(weights[m], same_env),
        "head AUROC": np.nan if scores_head is None else pair_auroc(scores_head, same_env),
    }
probes = pd.DataFrame(rows).T
probes.index.name = "method"
display(probes.round(3))

# %% tags=["remove-cell"]
_shares = probes[["env share", "episode share", "residual share"]].sum(axis=1)
assert np.allclose(_shares, 1.0, atol=1e-6), _shares

# %% [markdown]
# The three variance shares add up to 1. A perfect context would have an environment share of
# 1: no variation between the episodes of one environment, and none within an episode.
#
# ## How far we are from the paper
#
# The paper trains every model for 20 iterations of 50 epochs each, each epoch a full pass over
# all data collected so far. The book preset trains far less, so that the book builds in
# minutes. Here is the training budget in gradient steps, ours against the paper's protocol:

# %%
ours_steps = sum(int(row["steps"]) for row in results["ria"].losses)
protocol_steps = Config.for_scale("paper").gradient_steps(spec.episode_length)
print(f"gradient steps: ours ({SCALE}) {ours_steps}, paper protocol {protocol_steps}")
print(f"our run trains on {ours_steps / protocol_steps:.2%} of the paper's gradient steps")
ria_name, ablation = paper.METHOD_NAMES["ria"], paper.METHOD_NAMES["no_intervention"]
for metric in ("v_measure", "ari", "ami"):
    ours_ria = table.loc[ria_name, (metric, "ours")]
    ours_abl = table.loc[ablation, (metric, "ours")]
    theirs = table.loc[ria_name, (metric, "paper")]
    order = "above" if ours_ria > ours_abl else "not above"
    print(
        f"{metric:10s} RIA ours {ours_ria:.3f} vs paper {theirs:.3f};"
        f" ours is {order} our no-intervention ablation ({ours_abl:.3f})"
    )

# %% tags=["remove-cell"]
# The budget the preset promises is the one the run took, and it is a small fraction of the
# paper's; at this budget RIA's pooled ARI is far from the paper's.
assert ours_steps == cfg.gradient_steps(spec.episode_length), ours_steps
assert ours_steps / protocol_steps < 0.05, ours_steps / protocol_steps
assert table.loc[ria_name, ("ari", "ours")] < table.loc[ria_name, ("ari", "paper")] - 0.2

# %% [markdown]
# Our models train on a small fraction of the paper's gradient steps, on random-action data,
# with one seed. Differences of a few hundredths mean nothing here.
#
# :::{admonition} What else differs from the paper
# :class: dropdown
# The settings analysed differ from the paper's (which it does not state). So may the number
# of contexts, the policy that generated the histories, and the standardisation of $\hat z$
# before k-means (`cluster_scores(..., standardize=True)` tries the alternative).
# :::
#
# The research record answers the question with the stored **study**: the same analysis on models
# trained for 3,000 gradient steps, 10 seeds for each core pendulum method. Its measurement was
# fixed before its runs (kNN accuracy first, K-means with 50 restarts, nine training settings
# and every test setting). Its scores for `ria`, beside the paper's ARI:

# %%
study = load_estimates(Path("..") / "results" / "study")
study_ria = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
paper_ari = paper.CLUSTERING["pendulum"]["RIA"]["ari"]
for split in ("train", "test", "both"):
    knn, ari = study_ria[f"knn_{split}"], study_ria[f"ari_{split}"]
    print(
        f"{split:5s}: ria kNN accuracy {knn.mean():.3f} ± {knn.std(ddof=0):.3f}, ARI "
        f"{ari.mean():.3f} ± {ari.std(ddof=0):.3f} over {len(study_ria)} seeds "
        f"(paper's ARI {paper_ari:.3f})"
    )

# %% tags=["remove-cell"]
assert len(study_ria) == 10, len(study_ria)
_means = study_ria.mean(numeric_only=True)
# "far below the paper's": the training-settings ARI, the best of the three, below 0.7.
assert _means[["ari_train", "ari_test", "ari_both"]].max() == _means["ari_train"] < 0.7, _means
assert round(paper_ari, 3) == 0.937, paper_ari
# "pooling costs": the pooled kNN accuracy and ARI sit below both the train-only and the
# test-only ones.
for _m in ("knn", "ari"):
    assert _means[f"{_m}_both"] < min(_means[f"{_m}_train"], _means[f"{_m}_test"]), _m

# %% [markdown]
# Even trained this long, `ria`'s ARI on the training settings sits far below the paper's
# 0.937, and it is the best of the three. Pooling costs more. With as many clusters as
# settings, K-means and the kNN classifier must tell apart test settings far outside the
# training range. So the pooled scores sit below both the train-only and the test-only ones.
#
# The study measures the two MuJoCo families the same way: nine of HalfCheetah's 25 training
# settings, all four of Cripple HalfCheetah's, and every test setting of both. Beside each kNN
# accuracy is what guessing gives, one over the number of settings:

# %%
study_runs = load_results(Path("..") / "results" / "study")
mujoco_knn = {}
for env in ("halfcheetah", "cripple_halfcheetah"):
    ria_env = study[(study["env"] == env) & (study["method"] == "ria")]
    chance = study_runs[study_runs["env"] == env][["chance_train", "chance_test"]].mean()
    print(
        f"{env}, ria over {len(ria_env)} seeds: kNN accuracy on the training settings "
        f"{ria_env['knn_train'].mean():.3f} (chance {chance['chance_train']:.3f}), on the "
        f"test settings {ria_env['knn_test'].mean():.3f} (chance {chance['chance_test']:.3f})"
    )
    mujoco_knn[env] = (ria_env[["knn_train", "knn_test"]].mean(), chance)

# %% tags=["remove-cell"]
_hc_knn, _hc_chance = mujoco_knn["halfcheetah"]
_cr_knn, _cr_chance = mujoco_knn["cripple_halfcheetah"]
# HalfCheetah: above chance on both splits, far below the pendulum's training-settings kNN.
assert _hc_knn["knn_train"] > 1.5 * _hc_chance["chance_train"], (_hc_knn, _hc_chance)
assert _hc_knn["knn_test"] > 1.5 * _hc_chance["chance_test"], (_hc_knn, _hc_chance)
assert _hc_knn["knn_train"] < _means["knn_train"] - 0.3, (_hc_knn, _means)
# Cripple HalfCheetah: every training setting named, the two test settings at or below
# chance.
assert _cr_knn["knn_train"] > 0.97, _cr_knn
assert _cr_knn["knn_test"] <= _cr_chance["chance_test"], (_cr_knn, _cr_chance)
# The settings analysed: nine of HalfCheetah's 25 training settings, all 4 of Cripple's, and
# Cripple's two test settings (chance 0.5, Question 4's model answer).
assert len(get_family("halfcheetah").settings("train")) == 25
assert len(get_family("cripple_halfcheetah").settings("train")) == 4
assert round(1 / _hc_chance["chance_train"]) == 9 and round(1 / _cr_chance["chance_train"]) == 4
assert round(1 / _cr_chance["chance_test"]) == 2

# %% [markdown]
# The two families part ways. On **Cripple HalfCheetah**, `ria`'s contexts name each of the
# four training settings (which joint is crippled) all but perfectly. They name the two test
# settings (joints never crippled in training) no better than guessing. On **HalfCheetah**
# they name their setting more often than chance on both splits, but far less often than on
# the pendulum. The research record (R5) compares the methods on both.
#
# ## The same analysis on a saved run
#
# Everything in this chapter is one call for a run folder written by `ria train` or `ria run`:
#
# ```bash
# ria analyse runs/NAME
# ```
#
# It writes `analysis.json` (the scores, probes and AUROCs above) and the figures `pca.png`,
# `tsne.png`, `similarity.png` and `pair_scores.png` into the run folder. In Python,
# `ria_core.experiment.runs.analyse_run(load_run("runs/NAME"))` returns the same report as a
# dict.
#
# ## Exercises
#
# **Exercise 1.** Check the identity $v = 2hc / (h + c)$ on our own scores. From the
# homogeneity and completeness of our RIA row (`scores["ria"]`), compute its v-measure. Store
# it in `answer_1`, a float.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    h, c_ = scores["ria"]["homogeneity"], scores["ria"]["completeness"]
    answer_1 = 2 * h * c_ / (h + c_)

# %%
check_form("answer_1", answer_1, kind=float, low=0, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_1 = scores["ria"]["v_measure"]
check("answer_1", answer_1, expected_1, tol=1e-9, hint="h and c of our RIA row, in 2hc / (h + c)")

# %% [markdown]
# **Exercise 2.** Measure RIA's redundant information by hand. For `contexts["ria"]`, compute
# the share of the total sum of squares $\sum_i \lVert \hat z_i - \bar z \rVert^2$ that the
# environment explains, $\sum_e n_e \lVert \bar z_e - \bar z \rVert^2$. Here $\bar z_e$ is the
# mean context of setting $e$ (use `.labels`) and $n_e$ its number of contexts. Store the share
# in `answer_2`, a float between 0 and 1.

# %%
answer_2 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    Z, labels = contexts["ria"].Z, contexts["ria"].labels
    grand = Z.mean(axis=0)
    between = sum(
        (labels == e).sum() * np.sum((Z[labels == e].mean(axis=0) - grand) ** 2)
        for e in set(labels)
    )
    answer_2 = between / np.sum((Z - grand) ** 2)

# %%
check_form("answer_2", answer_2, kind=float, low=0, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
expected_2 = probes.loc["ria", "env share"]
hint_2 = "the between-setting sum of squares divided by the total sum of squares"
check("answer_2", answer_2, expected_2, tol=1e-6, hint=hint_2)

# %% [markdown]
# **Exercise 3.** The AUROC of a score is the probability that a random same-environment pair
# scores higher than a random different-environment pair (ties count one half). Compute it for
# RIA's similarities **to the anchor only**, `w = weights["ria"][i_anchor]`. Compare contexts of
# the anchor's setting (the anchor itself left out) with contexts of every other setting. Store
# it in `answer_3`, a float.

# %%
answer_3 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    c = contexts["ria"]
    w = weights["ria"][i_anchor]
    same = (c.labels == anchor) & (np.arange(len(c)) != i_anchor)
    pos, neg = w[same], w[c.labels != anchor]
    answer_3 = np.mean((pos[:, None] > neg[None, :]) + 0.5 * (pos[:, None] == neg[None, :]))

# %%
check_form("answer_3", answer_3, kind=float, low=0, high=1)

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page; run by make test and
# by `ria-grade`)
from sklearn.metrics import roc_auc_score

_keep = np.arange(len(contexts["ria"])) != i_anchor
expected_3 = roc_auc_score(contexts["ria"].labels[_keep] == anchor, weights["ria"][i_anchor][_keep])
check("answer_3", answer_3, expected_3, hint="leave the anchor itself out, and count ties one half")

# %% [markdown]
# **Question 4 (interpretation).** On Cripple HalfCheetah, `ria`'s contexts name each training
# setting almost perfectly, but the two test settings no better than guessing. What does the
# context encode, and why does that not carry over to a joint never crippled in training?
# Would more training seeds change this? Answer in two or three sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# The kNN accuracy is above 0.97 on the four training settings, and at or below chance (0.5,
# two test settings) on the test ones. So the context encodes *which of the trained dynamics*
# the history looks like, a label among four, not a physical quantity that extends to a new
# joint. A new crippled joint maps onto the trained contexts, so its two test settings look
# alike. More seeds would narrow the interval but not change this: it needs training settings
# that vary the quantity the test varies.
#
# *Grading:* full credit names the contrast (near 1 on training settings, chance on test) and
# explains it as interpolation among trained settings rather than a learned physical
# parameter; half credit for only the contrast.
# :::

# %% [markdown]
# ## Summary
#
# - The paper judges $\hat z$ by k-means against the true environment ids, by PCA and t-SNE
#   pictures, and by box plots of the similarity $w$ to an anchor. `cluster_scores`,
#   `clustering_table`, `plot_embedding_grid` and `plot_similarity_boxes` reproduce each.
# - The paper does not say which settings it analysed. `analysis_settings` makes ours
#   explicit, and every method is probed on the same random-action episodes.
# - The paper's homogeneity column (only 0 or 1) contradicts its own v-measure and
#   completeness; compare the other columns.
# - With the true parameters we can go further: probe R² of mass and length, the rank
#   correlation of the ACDE with the parameter distance, and the share of $\hat z$'s variance
#   that the environment explains. The rest is the redundant information.
# - Our book-scale models train on a small fraction of the paper's gradient steps, so our
#   scores are not the paper's. `ria analyse runs/NAME` repeats the analysis on any saved run.
#
# ## References
#
# - {cite:t}`guo2022relational`: Appendix "Quantitative Clustering Performance Comparison",
#   "Similarities Visualization", t-SNE and PCA figures.
# - {cite:t}`rosenberg2007vmeasure`: homogeneity, completeness, v-measure.
# - {cite:t}`hubert1985comparing`: ARI.
# - {cite:t}`vinh2010information`: AMI.
# - {cite:t}`vandermaaten2008visualizing`: t-SNE.
# - scikit-learn, "A demo of K-Means clustering on the handwritten digits data" and "Clustering
#   performance evaluation" (the paper's stated protocol).
# - {cite:t}`lee2020context` (CaDM).
# - {cite:t}`seo2020trajectory` (TMCL).
