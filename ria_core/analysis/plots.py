"""Figures of the learned contexts ẑ: embeddings, similarity boxes, pair-score distributions.

Every function draws on ``ax`` when given (else on a new figure) and returns the matplotlib
``Figure``; none calls ``plt.show``, so notebooks display the returned figure and scripts save it.
Close figures you no longer need (``plt.close(fig)``): pyplot keeps every open figure alive.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Literal

import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import PercentFormatter
from sklearn.decomposition import PCA
from sklearn.manifold import TSNE

from .clustering import METRICS
from .probes import block_means, pair_auroc, param_matrix

if TYPE_CHECKING:  # annotations only: contexts.py imports the rollout machinery
    from .contexts import Contexts

MAX_LEGEND_LABELS = 12
"""Up to this many environments get a legend entry each; more get a colorbar instead."""

TRAIN_COLOURS: tuple[str, ...] = (
    "#1f77b4",  # blue
    "#ff7f0e",  # orange
    "#2ca02c",  # green
    "#d62728",  # red
    "#9467bd",  # purple
    "#17becf",  # cyan
)
"""Colours of up to six training settings (matplotlib's most distinct tab10 hues)."""

TEST_COLOURS: tuple[str, ...] = (
    "#000000",  # black
    "#e377c2",  # pink
    "#8c564b",  # brown
    "#bcbd22",  # olive
    "#393b79",  # dark indigo
    "#005f5f",  # dark teal
)
"""Colours of up to six test settings: hues none of the training colours is close to."""

FRAME_PAD = 0.5
"""``train_view`` frames the axes on the training contexts, padded by this share of their span
on each side."""


def setting_colors(labels: np.ndarray, is_test: np.ndarray | None = None) -> dict:
    """One colour per setting, training and test settings drawn from two separate sets.

    Up to six training and six test settings get a colour of :data:`TRAIN_COLOURS` /
    :data:`TEST_COLOURS` each, in sorted label order, so that no test setting shares a hue
    with a training setting; more settings than that get the ``husl`` circle of hues instead.

    Args:
        labels: ``[N]`` setting of every row (repeats allowed).
        is_test: ``[N]`` boolean, ``True`` for rows of test settings; ``None``: all train.

    Returns:
        ``{label: hex colour}`` for every distinct label.
    """
    labels = np.asarray(labels)
    is_test = np.zeros(len(labels), bool) if is_test is None else np.asarray(is_test, bool)
    uniq = np.unique(labels)
    test_labels = {u for u in uniq if is_test[labels == u].any()}
    train_uniq = [u for u in uniq if u not in test_labels]
    test_uniq = [u for u in uniq if u in test_labels]
    if len(train_uniq) <= len(TRAIN_COLOURS) and len(test_uniq) <= len(TEST_COLOURS):
        colours = dict(zip(train_uniq, TRAIN_COLOURS, strict=False))
        colours.update(zip(test_uniq, TEST_COLOURS, strict=False))
        return {u: colours[u] for u in uniq}
    palette = sns.color_palette("husl", len(uniq)).as_hex()
    return dict(zip(uniq, palette, strict=True))


def embed_2d(
    Z: np.ndarray,
    method: Literal["pca", "tsne"] = "pca",
    seed: int = 0,
    fit_rows: np.ndarray | None = None,
) -> tuple[np.ndarray, tuple[str, str]]:
    """Project ẑ to 2-D with PCA or t-SNE.

    t-SNE's perplexity is ``min(30, (N - 1) / 3)`` (scikit-learn requires it below ``N``; a third
    of ``N`` keeps small sets from collapsing into one blob). t-SNE starts from the PCA layout, so
    it is deterministic given ``seed``. Up to ``N = 500`` it uses the exact gradient, which is
    faster there than the Barnes-Hut approximation (whose set-up dominates on small sets).

    Args:
        Z: ``[N, D_z]`` contexts; ``D_z == 1`` is padded with a zero column.
        method: ``"pca"`` or ``"tsne"``.
        seed: ``random_state`` of the projection.
        fit_rows: PCA only: ``[N]`` boolean, fit the axes on these rows alone and project every
            row onto them (e.g. the training settings, so that one far test setting cannot take
            over both axes). The axis labels then give the share of *these rows'* variance.

    Returns:
        ``[N, 2]`` coordinates and the two axis labels.
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim == 1:
        Z = Z[:, None]
    if Z.shape[1] < 2:
        Z = np.hstack([Z, np.zeros((len(Z), 2 - Z.shape[1]))])
    if method == "pca":
        fit = Z
        if fit_rows is not None:
            fit_rows = np.asarray(fit_rows, dtype=bool)
            if fit_rows.shape != (len(Z),) or fit_rows.sum() < 2:
                raise ValueError(
                    f"fit_rows must be a boolean [N = {len(Z)}] mask selecting at least 2 rows, "
                    f"got shape {fit_rows.shape} with {int(fit_rows.sum())} selected"
                )
            fit = Z[fit_rows]
        pca = PCA(n_components=2, random_state=seed).fit(fit)
        ev = pca.explained_variance_ratio_
        of = "" if fit_rows is None else " of the fitted rows"
        return pca.transform(Z), (f"PC 1 ({ev[0]:.0%}{of})", f"PC 2 ({ev[1]:.0%}{of})")
    if method == "tsne":
        if fit_rows is not None:
            raise ValueError("fit_rows applies to PCA only: t-SNE has no projection to reuse")
        perplexity = float(min(30.0, max(1.0, (len(Z) - 1) / 3)))
        tsne = TSNE(
            n_components=2,
            perplexity=perplexity,
            init="pca",
            learning_rate="auto",
            method="exact" if len(Z) <= 500 else "barnes_hut",
            random_state=seed,
        )
        return tsne.fit_transform(Z), ("t-SNE 1", "t-SNE 2")
    raise ValueError(f"method must be 'pca' or 'tsne', got {method!r}")


def setting_legend_handles(
    labels: np.ndarray, is_test: np.ndarray | None = None, label_names: Mapping | None = None
) -> list[Line2D]:
    """Legend entries for :func:`plot_embedding`: one per setting, in its colour and marker.

    Pass them to ``fig.legend(handles=...)`` to give a grid of embeddings one shared legend.

    Args:
        labels: ``[N]`` setting of every row.
        is_test: ``[N]`` boolean, ``True`` for rows of test settings; ``None``: all train.
        label_names: ``{label: display name}``; default ``str(label)``.

    Returns:
        One ``Line2D`` per distinct label, in sorted order, then (when there are test rows) two
        grey entries "train setting" (dot) and "test setting" (cross) for the marker shapes.
    """
    labels = np.asarray(labels)
    is_test = np.zeros(len(labels), bool) if is_test is None else np.asarray(is_test, bool)
    colours = setting_colors(labels, is_test)
    handles = []
    for u, colour in colours.items():
        test = bool(is_test[labels == u].any())
        handles.append(
            Line2D(
                [],
                [],
                ls="",
                marker="X" if test else "o",
                markersize=8 if test else 6,
                markerfacecolor=colour,
                markeredgecolor="white",
                color=colour,
                label=str(label_names.get(u, u)) if label_names else str(u),
            )
        )
    if is_test.any():
        handles += [
            Line2D([], [], ls="", marker="o", color="0.55", label="train setting"),
            Line2D([], [], ls="", marker="X", markersize=8, color="0.55", label="test setting"),
        ]
    return handles


def train_frame(Y: np.ndarray, train: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The frame of a 2-D projection around its training rows: their bounding box padded by
    :data:`FRAME_PAD` of its span on each side.

    Args:
        Y: ``[N, 2]`` projected contexts.
        train: ``[N]`` boolean, ``True`` for rows from training settings (at least one).

    Returns:
        ``(lo, hi)``, each ``[2]``: the lower-left and upper-right corners.
    """
    train = np.asarray(train, dtype=bool)
    if not train.any():
        raise ValueError("train_frame needs at least one training row; train is all False")
    lo, hi = Y[train].min(axis=0), Y[train].max(axis=0)
    pad = FRAME_PAD * np.maximum(hi - lo, 1e-9)
    return lo - pad, hi + pad


def plot_embedding(
    Z: np.ndarray,
    labels: np.ndarray,
    method: Literal["pca", "tsne"] = "pca",
    is_test: np.ndarray | None = None,
    label_names: Mapping | None = None,
    seed: int = 0,
    ax: Axes | None = None,
    title: str | None = None,
    train_view: bool = False,
    legend: bool = True,
) -> Figure:
    """Scatter a 2-D PCA / t-SNE of ẑ, coloured by setting, test settings marked apart.

    Train rows are dots and test rows filled crosses (as in the paper's figures, where some
    settings are test environments), coloured by :func:`setting_colors`. At most
    ``MAX_LEGEND_LABELS`` settings get a legend entry each; with more, colours follow the sorted
    label order and a colorbar names them.

    With ``train_view`` a far-away test setting cannot squeeze the rest into a blob: the PCA is
    fitted on the training rows only (t-SNE is fitted on all rows, as always), the axes frame
    the training rows padded by :data:`FRAME_PAD` of their span, and rows beyond the frame are
    drawn on its edge as hollow markers and counted in a note at the bottom of the axes.

    Args:
        Z: ``[N, D_z]`` contexts.
        labels: ``[N]`` environment of every row (sorted order fixes the colours).
        method: ``"pca"`` or ``"tsne"`` (see :func:`embed_2d`).
        is_test: ``[N]`` boolean, ``True`` for rows from test settings; ``None``: all train.
        label_names: ``{label: display name}``, e.g. ``{3: "mass=0.9"}``; default ``str(label)``.
        seed: ``random_state`` of the projection.
        ax: axes to draw on; default a new figure.
        title: axes title; default the method's name.
        train_view: fit (PCA) and frame the axes on the training rows, as described above.
        legend: draw the legend (or colorbar) on these axes; ``False`` for a grid of panels
            with one shared legend (:func:`setting_legend_handles`).

    Returns:
        The figure holding ``ax``.
    """
    labels = np.asarray(labels)
    n = len(labels)
    is_test = np.zeros(n, bool) if is_test is None else np.asarray(is_test, dtype=bool)
    if is_test.shape != (n,) or len(Z) != n:
        raise ValueError("Z, labels and is_test must have the same length")
    train = ~is_test
    use_train_view = train_view and train.sum() >= 2
    fit_rows = train if use_train_view and method == "pca" else None
    Y, (xlabel, ylabel) = embed_2d(Z, method=method, seed=seed, fit_rows=fit_rows)
    if fit_rows is not None:
        xlabel = xlabel.replace("of the fitted rows", "of train")
        ylabel = ylabel.replace("of the fitted rows", "of train")
    uniq, code = np.unique(labels, return_inverse=True)
    code = code.ravel()
    names = [str(label_names.get(u, u)) if label_names else str(u) for u in uniq]

    if ax is None:
        fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
    fig = ax.figure
    few = len(uniq) <= MAX_LEGEND_LABELS
    if few:
        cmap = ListedColormap(list(setting_colors(labels, is_test).values()))
    else:
        cmap = plt.get_cmap("viridis", len(uniq))
    norm = BoundaryNorm(np.arange(len(uniq) + 1) - 0.5, len(uniq))

    outside = np.zeros(n, bool)
    if use_train_view:
        lo, hi = train_frame(Y, train)
        outside = ((Y < lo) | (Y > hi)).any(axis=1)
        # Rows beyond the frame sit on its edge, hollow, so the reader sees where they went.
        Y = np.clip(Y, lo, hi)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])

    sc = None
    for test, marker, size in ((False, "o", 22), (True, "X", 46)):
        for beyond in (False, True):
            m = (is_test == test) & (outside == beyond)
            if not m.any():
                continue
            colours = cmap(norm(code[m]))
            sc = ax.scatter(
                Y[m, 0],
                Y[m, 1],
                c=code[m] if not beyond else None,
                cmap=cmap if not beyond else None,
                norm=norm if not beyond else None,
                facecolors="none" if beyond else None,
                edgecolors=colours if beyond else "white",
                marker=marker,
                s=size,
                alpha=0.85,
                linewidths=1.2 if beyond else 0.4,
                clip_on=False,
            )
    if outside.any():
        beyond_names = [names[i] for i in np.unique(code[outside])]
        ax.text(
            0.01,
            0.01,
            f"{int(outside.sum())} contexts beyond the frame, hollow on its edge:\n"
            + ", ".join(beyond_names),
            transform=ax.transAxes,
            fontsize="x-small",
            va="bottom",
            ha="left",
            color="0.25",
        )

    if legend and few:
        handles = setting_legend_handles(labels, is_test, label_names)
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize="small",
            frameon=False,
        )
    elif legend and sc is not None:
        cbar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="environment")
        ticks = np.unique(np.linspace(0, len(uniq) - 1, min(len(uniq), 8)).round().astype(int))
        cbar.set_ticks(ticks, labels=[names[i] for i in ticks])
        if is_test.any():
            ax.legend(
                handles=[
                    Line2D([], [], ls="", marker="o", color="0.4", label="train setting"),
                    Line2D([], [], ls="", marker="X", color="0.4", label="test setting"),
                ],
                fontsize="small",
            )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title if title is not None else {"pca": "PCA of ẑ", "tsne": "t-SNE of ẑ"}[method])
    return fig


def plot_embedding_grid(
    contexts_by_method: Mapping[str, Contexts],
    method: Literal["pca", "tsne"] = "pca",
    label_names: Mapping | None = None,
    seed: int = 0,
    train_view: bool = True,
    ncols: int = 3,
) -> Figure:
    """One :func:`plot_embedding` panel per method, with one legend for the whole grid.

    Args:
        contexts_by_method: ``{method name: Contexts}``, all from the same settings (their
            ``labels`` and ``is_test`` decide the colours and the legend; the first method's
            are used for the legend).
        method: ``"pca"`` or ``"tsne"``.
        label_names: ``{label: display name}``; default each ``Contexts``' own ``names``.
        seed: ``random_state`` of the projections.
        train_view: passed to every panel (see :func:`plot_embedding`).
        ncols: panels per row (fewer when there are fewer methods).

    Returns:
        The figure: one axes per method (spare axes of the last row hidden) and a legend.
    """
    if not contexts_by_method:
        raise ValueError("contexts_by_method is empty: give at least one method's Contexts")
    if ncols < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    names = list(contexts_by_method)
    ncols = min(ncols, len(names))
    nrows = -(-len(names) // ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.4 * ncols + 2.2, 4.0 * nrows), layout="constrained", squeeze=False
    )
    for ax, name in zip(axes.flat, names, strict=False):
        c = contexts_by_method[name]
        plot_embedding(
            c.Z,
            c.labels,
            method=method,
            is_test=c.is_test,
            label_names=label_names or c.names,
            seed=seed,
            ax=ax,
            title=name,
            train_view=train_view,
            legend=False,
        )
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    first = contexts_by_method[names[0]]
    fig.legend(
        handles=setting_legend_handles(first.labels, first.is_test, label_names or first.names),
        loc="outside right upper",
        frameon=False,
        fontsize="small",
    )
    return fig


def plot_similarity_boxes(
    w: np.ndarray,
    labels: np.ndarray,
    anchor_label,
    label_names: Mapping | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Box plot of the similarity between one anchor ẑ and ẑ from every setting (paper appendix).

    As the paper's figure describes it, the box spans the middle 50 % of the similarities and
    the whiskers reach the min and max; the solid line is the median and the dashed line the
    mean (the paper calls its middle line the average). One box per setting, in sorted label
    order; the anchor's setting is drawn in red.

    Args:
        w: ``[N]`` similarity between the anchor and each other ẑ, e.g. ``exp(-d / beta)``
            (leave out the anchor itself: its similarity to itself is trivially the maximum).
        labels: ``[N]`` setting of each of those ẑ.
        anchor_label: the anchor's setting (must occur in ``labels``).
        label_names: ``{label: display name}``; default ``str(label)``.
        ax: axes to draw on; default a new figure.
        title: axes title.

    Returns:
        The figure; ``ax.patches`` holds one box per setting.
    """
    w = np.asarray(w, dtype=float)
    labels = np.asarray(labels)
    if w.shape != labels.shape or w.ndim != 1:
        raise ValueError("w and labels must both be [N]")
    uniq = np.unique(labels)
    if anchor_label not in set(uniq.tolist()):
        raise ValueError(f"anchor_label {anchor_label!r} does not occur in labels")
    groups = [w[labels == u] for u in uniq]
    names = [str(label_names.get(u, u)) if label_names else str(u) for u in uniq]

    if ax is None:
        fig, ax = plt.subplots(figsize=(max(4.0, 0.45 * len(uniq) + 1.5), 4), layout="constrained")
    fig = ax.figure
    bp = ax.boxplot(
        groups,
        patch_artist=True,
        whis=(0, 100),
        showmeans=True,
        meanline=True,
        showfliers=False,
        widths=0.6,
    )
    for u, box in zip(uniq, bp["boxes"], strict=True):
        is_anchor = u == anchor_label
        box.set_facecolor("tab:red" if is_anchor else "tab:blue")
        box.set_alpha(0.85 if is_anchor else 0.45)
    for line in bp["medians"]:
        line.set_color("black")
    for line in bp["means"]:
        line.set_color("black")
        line.set_linestyle("--")
    ax.set_xticks(np.arange(1, len(uniq) + 1), names, rotation=45, ha="right")
    anchor_name = names[list(uniq).index(anchor_label)]
    ax.set_xlabel(f"setting (anchor: {anchor_name}, red)")
    ax.set_ylabel("similarity w to the anchor")
    if np.all((w >= 0) & (w <= 1)):
        ax.set_ylim(-0.02, 1.02)
    if title is not None:
        ax.set_title(title)
    return fig


def plot_pair_scores(
    scores: np.ndarray,
    same_env: np.ndarray,
    kind: Literal["hist", "violin"] = "hist",
    bins: int = 30,
    score_name: str = "score",
    max_pairs: int = 20_000,
    seed: int = 0,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Distributions of a pairwise score for same- vs different-environment pairs.

    All off-diagonal entries are used (a relational head need not be symmetric). The title
    reports the AUROC of the score for telling the two kinds of pairs apart (see
    :func:`~ria_core.analysis.probes.pair_auroc`).

    Args:
        scores: ``[N, N]`` pairwise score, e.g. the relational head's sigmoid or ``w``.
        same_env: ``[N, N]`` boolean, ``True`` where rows ``i`` and ``j`` share an environment
            (``labels[:, None] == labels[None, :]``).
        kind: ``"hist"`` (two density histograms on shared bins: ``2 * bins`` bars) or
            ``"violin"`` (two violins).
        bins: number of histogram bins.
        score_name: axis label of the score.
        max_pairs: violins only: each kind of pair is subsampled (with ``seed``) to at most this
            many, since the kernel density estimate is slow on millions of pairs.
        seed: subsampling seed.
        ax: axes to draw on; default a new figure.
        title: title prefix; the AUROC is appended.

    Returns:
        The figure.
    """
    scores = np.asarray(scores, dtype=float)
    same_env = np.asarray(same_env, dtype=bool)
    n = len(scores)
    if scores.shape != (n, n) or same_env.shape != (n, n):
        raise ValueError("scores and same_env must both be [N, N]")
    off = ~np.eye(n, dtype=bool)
    same = scores[off & same_env]
    diff = scores[off & ~same_env]
    auc = pair_auroc(scores, same_env)

    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    fig = ax.figure
    colours = {"same": "tab:red", "diff": "tab:blue"}
    parts = [("same", "same environment", same), ("diff", "different environments", diff)]
    if kind == "hist":
        edges = np.histogram_bin_edges(scores[off], bins=bins)
        for key, name, v in parts:
            if len(v):
                ax.hist(
                    v,
                    bins=edges,
                    density=True,
                    alpha=0.5,
                    color=colours[key],
                    label=f"{name} (n={len(v)}, mean={v.mean():.3f})",
                )
        ax.set_xlabel(score_name)
        ax.set_ylabel("density")
        ax.legend(fontsize="small")
    elif kind == "violin":
        rng = np.random.default_rng(seed)
        kept = [
            (k, nm, rng.choice(v, max_pairs, replace=False) if len(v) > max_pairs else v)
            for k, nm, v in parts
            if len(v) > 1
        ]
        vp = ax.violinplot([v for _, _, v in kept], showmeans=True, showextrema=True)
        for body, (key, _, _) in zip(vp["bodies"], kept, strict=True):
            body.set_facecolor(colours[key])
            body.set_alpha(0.5)
        ax.set_xticks(np.arange(1, len(kept) + 1), [nm for _, nm, _ in kept])
        ax.set_ylabel(score_name)
    else:
        raise ValueError(f"kind must be 'hist' or 'violin', got {kind!r}")
    head = f"{title} - " if title else ""
    ax.set_title(f"{head}AUROC same vs different = {auc:.3f}")
    return fig


def plot_scores_bar(
    scores_by_method: Mapping[str, Mapping[str, float]],
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Grouped bars of the five clustering scores, one colour per method (:func:`method_colors`).

    Args:
        scores_by_method: ``{method: cluster_scores(...)}``, keyed by method names
            (``"ria"``, ``"cadm"``, ...) so that each method has its colour of every figure.
        ax: axes to draw on; default a new figure.
        title: axes title.

    Returns:
        The figure (``len(METRICS) * n_methods`` bars).
    """
    methods = list(scores_by_method)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.5, 3.8), layout="constrained")
    fig = ax.figure
    x = np.arange(len(METRICS))
    width = 0.8 / max(1, len(methods))
    colours = method_colors(methods)
    for i, m in enumerate(methods):
        vals = [float(scores_by_method[m].get(k, np.nan)) for k in METRICS]
        ax.bar(x + (i - (len(methods) - 1) / 2) * width, vals, width, label=m, color=colours[m])
    ax.set_xticks(x, ["homo", "compl", "v-meas", "ARI", "AMI"])
    ax.set_ylabel("score")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.legend(fontsize="small")
    if title is not None:
        ax.set_title(title)
    return fig


# --- helpers shared by the chapters -------------------------------------------------------------

_METHOD_PALETTE: dict[str, str] = {
    # The three methods a chapter compares most often get the three most distinct colours;
    # each ``*_symmetric`` variant is the light shade of its parent, so a reader sees the pair.
    "ria": "#1f77b4",
    "no_intervention": "#ff7f0e",
    "true_label": "#2ca02c",
    "pets": "#d62728",
    "cadm": "#9467bd",
    "tmcl": "#8c564b",
    "tmcl_no_adapt": "#e377c2",
    "ria_backward": "#bcbd22",
    "ria_no_dist": "#17becf",
    "ria_symmetric": "#aec7e8",
    "no_intervention_symmetric": "#ffbb78",
    "true_label_symmetric": "#98df8a",
    # The known-parameters control: black, the ceiling every other method is read against.
    "known_params": "#000000",
}
"""The book's one method -> colour mapping (matplotlib's tab10/tab20 colours)."""

_EXTRA_COLOURS: tuple[str, ...] = ("#7f7f7f", "#393b79", "#637939", "#8c6d31", "#843c39")
"""Colours for names that are not methods (e.g. "paper"), handed out in the order asked."""


def method_colors(methods: Iterable[str]) -> dict[str, str]:
    """The colour of each method, the same in every figure of the book.

    Names are matched case-insensitively against the method names of ``ria_core.method.methods``
    (``"RIA"`` and ``"ria"`` get the same colour). A name that is no method gets one of a few
    reserved colours in the order given, so its colour is stable only within one call.

    Args:
        methods: method names, e.g. ``["ria", "no_intervention", "true_label"]``.

    Returns:
        ``{name: hex colour}`` for every name given, keys spelled as given.

    Raises:
        ValueError: more non-method names than reserved colours (the list says which).
    """
    names = list(dict.fromkeys(methods))
    colours: dict[str, str] = {}
    others = [n for n in names if n.lower() not in _METHOD_PALETTE]
    if len(others) > len(_EXTRA_COLOURS):
        raise ValueError(
            f"at most {len(_EXTRA_COLOURS)} names that are not methods get a colour, got "
            f"{others}; methods are {', '.join(_METHOD_PALETTE)}"
        )
    spare = iter(_EXTRA_COLOURS)
    for name in names:
        colours[name] = _METHOD_PALETTE.get(name.lower()) or next(spare)
    return colours


# --- figures of chapter 3: the ACDE --------------------------------------------------------------

PAIR_KIND_COLOURS: dict[str, str] = {
    "same trajectory": "#1f77b4",  # blue
    "same setting, other trajectory": "#2ca02c",  # green
    "different settings": "#d62728",  # red
}
"""One colour per kind of pair of :func:`~ria_core.analysis.probes.pair_masks`."""


def plot_state_effect(
    grid: np.ndarray,
    cde: np.ndarray,
    states_by_group: Mapping[str, np.ndarray],
    s_star: float | None = None,
) -> Figure:
    """How a direct effect depends on the state, and which states each group visits.

    Left: the CDE as a function of a scalar state; right: one density histogram of the
    states of each group (e.g. of each environment), on shared bins. A dotted line marks
    ``s_star`` (e.g. where the CDE changes sign) in both panels.

    Args:
        grid: ``[G]`` states at which ``cde`` is given, increasing.
        cde: ``[G]`` direct effect at each state of ``grid``.
        states_by_group: ``{legend label: [n_g] states}``, one histogram per entry.
        s_star: a state to mark, or ``None``.

    Returns:
        The figure, two axes; each has its own legend (their entries differ).
    """
    grid = np.asarray(grid, dtype=float)
    cde = np.asarray(cde, dtype=float)
    if grid.ndim != 1 or cde.shape != grid.shape:
        raise ValueError(f"grid and cde must both be [G], got {grid.shape} and {cde.shape}")
    if not states_by_group:
        raise ValueError("states_by_group is empty: give at least one group of states")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.6), layout="constrained")
    left.plot(grid, cde, "k-", label="CDE(s)")
    left.axhline(0, color="gray", lw=0.8)
    right_states = np.concatenate([np.ravel(s) for s in states_by_group.values()])
    bins = np.histogram_bin_edges(right_states, bins=40)
    for label, states in states_by_group.items():
        right.hist(np.ravel(states), bins=bins, histtype="step", density=True, label=label)
    if s_star is not None:
        for ax in (left, right):
            ax.axvline(s_star, color="gray", ls=":", label="$s^*$" if ax is left else None)
    left.set(xlabel="state $s_t$", ylabel="CDE", title="the direct effect depends on the state")
    right.set(xlabel="state $s_t$", ylabel="density", title="the states each group visits")
    left.legend(fontsize=8)
    right.legend(fontsize=8)
    return fig


def plot_acde_blocks(
    d: np.ndarray,
    traj_ids: np.ndarray,
    params: np.ndarray,
    log: bool = True,
) -> Figure:
    """An ACDE matrix with its trajectory blocks, and its block means against the physics.

    Left: the matrix as a heatmap, with white lines between runs of equal ``traj_ids`` (sort
    the rows by trajectory first, so that each trajectory is one block). Right: for every pair
    of trajectories the mean of ``d`` over their block
    (:func:`~ria_core.analysis.probes.block_means`) against the Euclidean distance of their
    true parameters, and, at parameter distance 0, the mean within each trajectory.

    Args:
        d: ``[N, N]`` ACDE distances between the contexts of a batch.
        traj_ids: ``[N]`` trajectory of every row.
        params: ``[N, p]`` true parameters of every row's setting (``[N]`` if ``p == 1``).
        log: compare ``log(params)`` (a 10 % change counts the same at any size).

    Returns:
        The figure, two axes: ``axes[0].images[0]`` is the heatmap, ``axes[1].collections``
        the pairs of trajectories (first) and the within-trajectory means (second).
    """
    d = np.asarray(d, dtype=float)
    traj_ids = np.asarray(traj_ids)
    n = len(traj_ids)
    if d.shape != (n, n):
        raise ValueError(f"d must be [N, N] with N = len(traj_ids) = {n}, got {d.shape}")
    P = param_matrix(params, n, log)
    means, labels = block_means(d, traj_ids)
    first_row = [int(np.flatnonzero(traj_ids == t)[0]) for t in labels]
    P_traj = P[first_row]  # [G, p] one parameter vector per trajectory
    param_dist = np.linalg.norm(P_traj[:, None] - P_traj[None, :], axis=-1)

    fig, (left, right) = plt.subplots(1, 2, figsize=(11.5, 4.6), layout="constrained")
    im = left.imshow(d, cmap="viridis")
    for edge in np.flatnonzero(traj_ids[1:] != traj_ids[:-1]) + 0.5:
        left.axhline(edge, color="w", lw=0.4)
        left.axvline(edge, color="w", lw=0.4)
    left.set(xlabel="context $j$", ylabel="context $i$", title="ACDE matrix of one batch (eq. 5)")
    fig.colorbar(im, ax=left, shrink=0.85)
    iu = np.triu_indices(len(labels), k=1)
    right.scatter(param_dist[iu], means[iu], s=14, label="two trajectories")
    right.scatter(
        np.zeros(len(labels)), np.diag(means), s=14, marker="x", label="within one trajectory"
    )
    right.set(
        xlabel="distance of the true settings" + (" (log parameters)" if log else ""),
        ylabel="mean ACDE of the block",
        title="ACDE against the physics",
    )
    right.legend(fontsize=8)
    return fig


def plot_cost_curves(
    timings: Mapping[str, Mapping[int, float]],
    labels: Mapping[str, str] | None = None,
    guide: str | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Wall times against the batch size on log-log axes, with an optional ``B^2`` guide.

    Args:
        timings: ``{way: {B: seconds}}``, one line per way of computing (drawn in ms).
        labels: ``{way: legend label}``; default the keys.
        guide: a key of ``timings``: draw ``t proportional to B^2`` through its point at its
            largest ``B`` (dotted black), or ``None`` for no guide.
        ax: axes to draw on; default a new figure.
        title: axes title.

    Returns:
        The figure; ``ax.lines`` holds one line per way, then the guide.
    """
    if not timings or not all(timings.values()):
        raise ValueError("timings is empty or holds a way with no timing")
    if guide is not None and guide not in timings:
        raise ValueError(f"guide must be one of {list(timings)} or None, got {guide!r}")
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.2, 4.0), layout="constrained")
    fig = ax.figure
    for i, (way, times) in enumerate(timings.items()):
        marker = "os^vDp"[i % 6]
        bs = sorted(times)
        label = labels.get(way, way) if labels else way
        ax.loglog(bs, [1e3 * times[b] for b in bs], f"{marker}-", label=label)
    if guide is not None:
        bs = np.array(sorted(timings[guide]), dtype=float)
        anchor = 1e3 * timings[guide][int(bs[-1])]
        ax.loglog(bs, anchor * (bs / bs[-1]) ** 2, "k:", label=r"$\propto B^2$")
    ax.set(xlabel="batch size $B$", ylabel="time (ms), best of a few")
    if title is not None:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    return fig


def plot_subsample_errors(
    errors: Mapping[int, np.ndarray],
    mean_errors: Mapping[int, float],
    n_total: int,
    ax: Axes | None = None,
) -> Figure:
    """Relative error of an average over ``n`` of ``n_total`` states, against ``n``.

    Draws the mean and standard deviation of the single draws' errors, the error of the
    average of the draws, and the finite-population curve
    ``sqrt((n_total - n) / (n (n_total - 1)))``, scaled to pass through the single-draw mean
    at the smallest ``n`` (the standard deviation of a mean of ``n`` values drawn without
    replacement from ``n_total`` is proportional to it).

    Args:
        errors: ``{n: [draws] relative errors of single draws}``.
        mean_errors: ``{n: relative error of the average of those draws}``, same keys.
        n_total: number of states the draws were taken from (every ``n`` must be smaller).
        ax: axes to draw on; default a new figure.

    Returns:
        The figure; ``ax.lines`` holds the single draws' means, the average's errors and the
        curve, in that order.
    """
    ns = np.array(sorted(errors))
    if len(ns) == 0 or set(mean_errors) != set(errors):
        raise ValueError("errors and mean_errors must share the same, non-empty set of n")
    if ns[0] < 1 or ns[-1] >= n_total:
        raise ValueError(f"every n must lie in 1 .. n_total - 1 = {n_total - 1}, got {list(ns)}")
    single = np.array([np.mean(errors[n]) for n in ns])
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.2, 4.0), layout="constrained")
    fig = ax.figure
    n_draws = len(np.ravel(errors[ns[0]]))
    ax.errorbar(
        ns,
        single,
        yerr=[np.std(errors[n]) for n in ns],
        fmt="o-",
        capsize=3,
        label=f"one draw (mean and sd over {n_draws})",
    )
    ax.plot(ns, [mean_errors[n] for n in ns], "s--", label=f"average of the {n_draws} draws")
    fpc = np.sqrt((n_total - ns) / (ns * (n_total - 1)))
    curve_label = r"$\propto \sqrt{(n_{\mathrm{acde}}-n)/(n(n_{\mathrm{acde}}-1))}$"
    ax.plot(ns, fpc * single[0] / fpc[0], "k:", label=curve_label)
    ax.set(xscale="log", yscale="log", xlabel="states averaged over, $n$", ylabel="relative error")
    ax.minorticks_off()
    ax.set_xticks(ns, labels=[str(n) for n in ns])
    ax.set_title(rf"state-subsample estimate of the ACDE ($n_{{\mathrm{{acde}}}}$ = {n_total})")
    ax.legend(fontsize=8)
    return fig


def plot_distance_to_similarity(
    d: np.ndarray,
    w: np.ndarray,
    beta: float,
    masks: Mapping[str, np.ndarray],
    betas: Iterable[float] = (0.2, 0.6, 1.0, 2.0),
) -> Figure:
    """The map ``w = exp(-d / (beta std(d)))`` and the similarities it gives each kind of pair.

    Left: the curve ``exp(-x / beta)`` for each of ``betas`` over the normalised distance
    ``x = d / std(d)``, and the off-diagonal pairs of the batch as points. Right: one density
    histogram of ``w`` per kind of pair that occurs (kinds with an empty mask are left out),
    in the colours of :data:`PAIR_KIND_COLOURS`.

    Args:
        d: ``[N, N]`` distances of the batch.
        w: ``[N, N]`` their similarities (``similarity_weights(d, beta)``).
        beta: the ``beta`` that gave ``w``.
        masks: ``{kind: [N, N] bool}``, e.g. :func:`~ria_core.analysis.probes.pair_masks`.
        betas: the ``beta`` of each curve of the left panel.

    Returns:
        The figure, two axes with a legend each (a curve per ``beta`` on the left, a kind of
        pair per histogram on the right).
    """
    d = np.asarray(d, dtype=float)
    w = np.asarray(w, dtype=float)
    n = len(d)
    if d.shape != (n, n) or w.shape != (n, n):
        raise ValueError(f"d and w must both be [N, N], got {d.shape} and {w.shape}")
    if not beta > 0:
        raise ValueError(f"beta must be positive, got {beta!r}")
    spread = d.std()
    if not spread > 0:
        raise ValueError("d is constant: its spread std(d) is 0, so d / std(d) is undefined")
    off = ~np.eye(n, dtype=bool)
    d_norm = d / spread
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    x = np.linspace(0, max(3.0, float(d_norm.max())), 200)
    betas = list(betas)
    # A sequential palette for the curves: they order by beta, and no curve shares a colour
    # with a kind of pair in the right panel.
    shades = plt.cm.viridis(np.linspace(0.15, 0.85, len(betas)))
    for b, shade in zip(betas, shades, strict=True):
        left.plot(x, np.exp(-x / b), color=shade, label=rf"$\beta$ = {b}")
    left.plot(
        d_norm[off], w[off], ".", ms=2, color="k", alpha=0.3, label=rf"this batch, $\beta$ = {beta}"
    )
    left.set(xlabel=r"$d / \mathrm{std}(d)$", ylabel="$w$", title="distance to similarity")
    left.legend(fontsize=8)
    bins = np.linspace(0, 1, 41)
    for kind, mask in masks.items():
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (n, n):
            raise ValueError(f"mask {kind!r} must be [N, N] = ({n}, {n}), got {mask.shape}")
        if mask.any():
            colour = PAIR_KIND_COLOURS.get(kind)
            right.hist(
                w[mask], bins=bins, density=True, histtype="step", lw=1.5, color=colour, label=kind
            )
    right.set(xlabel=rf"$w$ ($\beta$ = {beta})", ylabel="density", title="similarity by pair")
    right.legend(fontsize=8)
    return fig


# --- figure of chapter 6: how big a planner ------------------------------------------------------

BUDGET_SPLIT_COLOURS: dict[str, str] = {"train": "#1f77b4", "test": "#d62728"}
"""Colour of each split in :func:`plot_planner_budget`."""

BUDGET_COSTS: dict[str, str] = {
    "model_cpu_s_per_env_step": "CPU s per env step, learned book-scale model, one thread",
    "oracle_cpu_s_per_env_step": "CPU s per env step, oracle, one thread",
    "evaluations_per_env_step": "model evaluations per env step",
}
"""The costs :func:`plot_planner_budget` can put on its x axis, with their axis labels."""


def plot_planner_budget(
    result: Mapping,
    cost: str = "model_cpu_s_per_env_step",
    floor: float = -0.6,
    axes: Sequence[Axes] | None = None,
    title: str | None = None,
) -> Figure:
    """Oracle MPC return against the planner's cost, one point per budget; a panel per split.

    The y axis is the change of a budget's mean return against the paper planner's,
    ``(R - R_paper) / |R_paper|`` (0: as good; -3%: 3% lower), so that the panels share it.

    Args:
        result: the JSON of ``bench/planner_budget.py`` (``bench/results/planner_budget.json``):
            its ``budgets`` (each with ``name``, ``horizon``, ``population``, ``iterations``,
            ``returns[split]["mean"]`` and the costs of :data:`BUDGET_COSTS`),
            ``paper_budget``, ``chosen`` and ``tolerance``.
        cost: the cost on the (log) x axis, a key of :data:`BUDGET_COSTS`: by default the
            seconds of a learned model of the book preset, the cost that decides the budget.
        floor: the lowest change drawn; a budget further below is drawn on this line as a
            downward triangle.
        axes: two axes to draw the train and the test panel on; default a new figure.
        title: figure title.

    Returns:
        The figure. In each panel (train, then test) ``ax.collections`` holds the budgets'
        points (at ``floor`` for those below it), the paper planner's star and the chosen
        budget's ring; ``ax.lines`` the triangles of the budgets below the floor, the zero line
        and the tolerance line; ``ax.texts`` the labels ``H/P/I``, in the order of
        ``result["budgets"]``, each placed where it overlaps no label before it if it can.
    """
    budgets = list(result["budgets"])
    if not budgets:
        raise ValueError("result holds no budgets")
    if cost not in BUDGET_COSTS:
        raise ValueError(f"cost must be one of {list(BUDGET_COSTS)}, got {cost!r}")
    tol = float(result["tolerance"])
    if not floor < -tol:
        raise ValueError(f"floor must be below minus the tolerance, got {floor}")
    by_name = {b["name"]: b for b in budgets}
    paper, chosen = by_name[result["paper_budget"]], by_name[result["chosen"]["name"]]
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.2), sharey=True, layout="constrained")
    if len(axes) != 2:
        raise ValueError(f"axes must be two axes (train, test), got {len(axes)}")
    fig = axes[0].figure
    x = np.array([b[cost] for b in budgets], dtype=float)

    def change(b: Mapping, split: str) -> float:
        ref = paper["returns"][split]["mean"]
        return (b["returns"][split]["mean"] - ref) / abs(ref)

    changes = {s: np.array([change(b, s) for b in budgets]) for s in BUDGET_SPLIT_COLOURS}
    top = max(0.1, max(float(c.max()) for c in changes.values()) + 0.05)
    for ax, (split, colour) in zip(axes, BUDGET_SPLIT_COLOURS.items(), strict=True):
        y = changes[split]
        below = y < floor
        ax.scatter(x, np.maximum(y, floor), s=24, color=colour)
        ax.plot(x[below], np.full(below.sum(), floor), "v", color=colour, ms=7)
        ax.scatter([paper[cost]], [0.0], s=170, marker="*", color=colour, edgecolors="k", zorder=3)
        ax.scatter(
            [chosen[cost]],
            [max(change(chosen, split), floor)],
            s=150,
            facecolors="none",
            edgecolors="k",
            linewidths=1.4,
            zorder=3,
        )
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.axhline(-tol, color="k", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_ylim(floor - 0.05, top)
        ax.yaxis.set_major_formatter(PercentFormatter(1.0))
        ax.set_title(f"{split} settings", fontsize=9)
        ax.set_xlabel(BUDGET_COSTS[cost], fontsize=8)
        labels = [f"{b['horizon']}/{b['population']}/{b['iterations']}" for b in budgets]
        _place_labels(ax, x, np.maximum(y, floor), labels)
    axes[0].set_ylabel("mean return vs the paper planner's")
    handles = [
        Line2D([], [], ls="", marker="v", color="0.5", label=f"below {floor:.0%}"),
        Line2D([], [], ls="", marker="*", ms=11, color="0.6", mec="k", label="paper planner"),
        Line2D([], [], ls="", marker="o", ms=10, mfc="none", mec="k", label="chosen budget"),
        Line2D([], [], ls="--", color="k", lw=0.8, label=f"{tol:.0%} below the paper's"),
    ]
    axes[1].legend(
        handles=handles,
        fontsize=7,
        loc="lower right",
        title="labels: horizon/candidates/iterations",
        title_fontsize=7,
    )
    if title is not None:
        fig.suptitle(title, fontsize=10)
    return fig


def _place_labels(ax: Axes, x: np.ndarray, y: np.ndarray, labels: list[str]) -> None:
    """Label each point ``(x, y)``, at the first of a few offsets where the label's box (its
    size estimated from the font) overlaps no earlier label, else at the first offset."""
    fontsize = 6.5
    height = fontsize * 1.2
    offsets = [(3, 3), (3, -10), (-3, 3), (-3, -10), (3, 11), (3, -18), (-3, 11), (-3, -18)]
    to_points = ax.transData.transform  # display pixels; converted to points below
    scale = 72.0 / ax.figure.dpi
    placed: list[tuple[float, float, float, float]] = []
    for xi, yi, text in zip(x, y, labels, strict=True):
        px, py = (v * scale for v in to_points((xi, yi)))
        width = fontsize * 0.6 * len(text)
        choice = offsets[0]
        for dx, dy in offsets:
            left = px + dx if dx >= 0 else px + dx - width
            box = (left, py + dy, left + width, py + dy + height)
            if not any(
                box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in placed
            ):
                choice = (dx, dy)
                break
        dx, dy = choice
        left = px + dx if dx >= 0 else px + dx - width
        placed.append((left, py + dy, left + width, py + dy + height))
        ax.annotate(
            text,
            (xi, yi),
            xytext=(dx, dy),
            textcoords="offset points",
            ha="left" if dx >= 0 else "right",
            fontsize=fontsize,
            color="0.3",
        )
