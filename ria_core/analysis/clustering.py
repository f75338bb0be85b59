"""K-means clustering scores of the learned contexts ẑ, as in the paper's appendix tables.

The paper (Appendix "Quantitative Clustering Performance Comparison") runs K-means on ẑ, predicts
each ẑ's environment id and scores the prediction against the true id with scikit-learn's
clustering metrics, following scikit-learn's "demo of K-means" example. That example sets
``k`` to the number of true classes, which is what :func:`cluster_scores` does.

Standardisation: the paper does not say whether ẑ was standardised. The default here is the raw
ẑ, because the relational head and the prediction head both see the raw ẑ, so its raw geometry
is what the method shapes. ``standardize=True`` rescales every dimension to unit variance first,
which matters when a few dimensions with a large spread but no environment information would
otherwise dominate K-means' Euclidean distances.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from sklearn.cluster import KMeans
from sklearn.metrics import (
    adjusted_mutual_info_score,
    adjusted_rand_score,
    completeness_score,
    homogeneity_score,
    v_measure_score,
)
from sklearn.preprocessing import StandardScaler

SCORES = {
    "homogeneity": ("homogeneity", homogeneity_score),
    "completeness": ("completeness", completeness_score),
    "v_measure": ("v-measure", v_measure_score),
    "ari": ("ARI", adjusted_rand_score),
    "ami": ("AMI", adjusted_mutual_info_score),
}
"""The clustering scores, in the column order of the paper's tables: the key in
``analysis.json``, the column title, and ``scorer(true_labels, predicted_labels)``. A score added
here is computed, stored and reported everywhere (with no paper value beside it)."""

METRICS: tuple[str, ...] = tuple(SCORES)
"""The scores' keys, in the paper's order (homo, compl, v-meas, ARI, AMI)."""

METRIC_TITLES: dict[str, str] = {name: title for name, (title, _) in SCORES.items()}
"""Each score's column title."""

_SCORERS = {name: scorer for name, (_, scorer) in SCORES.items()}


def kmeans_labels(
    Z: np.ndarray, k: int, seed: int = 0, n_init: int = 10, standardize: bool = False
) -> np.ndarray:
    """Cluster ẑ with K-means.

    Args:
        Z: ``[N, dz]`` contexts.
        k: number of clusters.
        seed: K-means' ``random_state``.
        n_init: K-means restarts (set explicitly: scikit-learn's default changed across versions).
        standardize: rescale each dimension of ``Z`` to zero mean and unit variance first.

    Returns:
        ``[N]`` cluster index of every row.
    """
    Z = _as_2d(Z)
    if standardize:
        Z = StandardScaler().fit_transform(Z)
    km = KMeans(n_clusters=k, n_init=n_init, random_state=seed)
    return km.fit_predict(Z)


def cluster_scores(
    Z: np.ndarray,
    labels: np.ndarray,
    seed: int = 0,
    n_init: int = 10,
    standardize: bool = False,
) -> dict[str, float]:
    """Score a K-means clustering of ẑ against the true environment labels.

    ``k`` is the number of distinct labels. All five scores come from ``sklearn.metrics`` with
    the true labels first; homogeneity, completeness and v-measure lie in [0, 1], ARI and AMI are
    about 0 for a clustering unrelated to the labels and 1 for a perfect one.

    Args:
        Z: ``[N, dz]`` contexts (one row per history window / transition segment).
        labels: ``[N]`` true environment id of every row (any hashable dtype).
        seed: K-means' ``random_state``; the scores are deterministic given it.
        n_init: K-means restarts.
        standardize: see the module docstring; default ``False`` (raw ẑ).

    Returns:
        ``{"homogeneity", "completeness", "v_measure", "ari", "ami"}`` as floats.
    """
    Z = _as_2d(Z)
    labels = np.asarray(labels)
    if labels.shape != (len(Z),):
        raise ValueError(f"labels must have shape ({len(Z)},), got {labels.shape}")
    k = len(np.unique(labels))
    if k < 2:
        raise ValueError("cluster_scores needs at least two distinct labels")
    pred = kmeans_labels(Z, k, seed=seed, n_init=n_init, standardize=standardize)
    return {name: float(_SCORERS[name](labels, pred)) for name in METRICS}


def clustering_table(
    scores_by_method: Mapping[str, Mapping[str, float]],
    paper: Mapping[str, Sequence[float] | Mapping[str, float]] | None = None,
    digits: int | None = 3,
) -> pd.DataFrame:
    """Lay scores out as the paper's table: rows = methods, columns = the five metrics.

    Args:
        scores_by_method: ``{method: cluster_scores(...)}``.
        paper: the paper's numbers for the same family, e.g.
            ``tables["results_paper"]["clustering"]["pendulum"]``: ``{method: [five numbers in
            METRICS order]}`` or ``{method: {metric: value}}``; keys starting with ``_`` are
            skipped. Methods only in ``paper`` get a row with NaN for ours.
        digits: round to this many decimals (``None``: no rounding).

    Returns:
        Without ``paper``: columns = ``METRICS``. With ``paper``: two-level columns
        ``(metric, "ours" | "paper")`` so each of our numbers sits beside the paper's.
        (The paper's homogeneity column holds only 0 or 1, which cannot be right for its other
        values; read it with care.)
    """
    ours = pd.DataFrame(
        {m: [float(s.get(k, np.nan)) for k in METRICS] for m, s in scores_by_method.items()},
        index=list(METRICS),
    ).T
    if paper is None:
        table = ours.reindex(columns=list(METRICS))
    else:
        paper_rows = {}
        for method, values in paper.items():
            if method.startswith("_"):
                continue
            if isinstance(values, Mapping):
                paper_rows[method] = [float(values.get(k, np.nan)) for k in METRICS]
            else:
                if len(values) != len(METRICS):
                    raise ValueError(f"paper[{method!r}] must hold {len(METRICS)} numbers")
                paper_rows[method] = [float(v) for v in values]
        theirs = pd.DataFrame(paper_rows, index=list(METRICS)).T
        methods = list(ours.index) + [m for m in theirs.index if m not in ours.index]
        table = pd.concat(
            {"ours": ours.reindex(methods), "paper": theirs.reindex(methods)}, axis=1
        ).swaplevel(axis=1)
        table = table.reindex(
            columns=pd.MultiIndex.from_product([list(METRICS), ["ours", "paper"]])
        )
    table.index.name = "method"
    return table.round(digits) if digits is not None else table


def _as_2d(Z: np.ndarray) -> np.ndarray:
    Z = np.asarray(Z, dtype=float)
    if Z.ndim == 1:
        Z = Z[:, None]
    if Z.ndim != 2:
        raise ValueError(f"Z must be [N, dz], got shape {Z.shape}")
    return Z


# ---------------------------------------------------------------------- measures that do not flip
SPREAD_INERTIA = 0.02
"""K-means solutions within this fraction of the best inertia count as equally good ones: the
ARI's spread over them (:func:`kmeans_solutions`) is how much the choice between near-ties
moves it."""


def kmeans_solutions(
    Z: np.ndarray,
    labels: np.ndarray,
    restarts: int = 50,
    seed: int = 0,
    tolerance: float = SPREAD_INERTIA,
) -> dict:
    """K-means with ``restarts`` single-start fits, the best one scored, and the ARI's spread.

    Fit ``i`` uses ``random_state = seed + i`` and one initialisation, so the best of them is
    K-means with ``restarts`` restarts. Its five scores (:data:`METRICS`) are the result; beside
    them, the ARI of every solution whose inertia is within ``tolerance`` of the best one: a
    measure that moves between such near-ties is not a property of the contexts alone.

    Args:
        Z: ``[N, dz]`` contexts.
        labels: ``[N]`` true setting labels (at least two distinct).
        restarts: single-start fits (at least 1).
        seed: ``random_state`` of the first fit.
        tolerance: relative inertia gap of a near-tie.

    Returns:
        The five scores of the best fit, plus ``ari_min`` and ``ari_max`` over the near-ties
        and ``near_ties``, how many fits were within ``tolerance`` (the best included).
    """
    Z = _as_2d(Z)
    labels = np.asarray(labels)
    if labels.shape != (len(Z),):
        raise ValueError(f"labels must have shape ({len(Z)},), got {labels.shape}")
    if restarts < 1:
        raise ValueError(f"restarts must be >= 1, got {restarts}")
    k = len(np.unique(labels))
    if k < 2:
        raise ValueError("kmeans_solutions needs at least two distinct labels")
    fits = [KMeans(n_clusters=k, n_init=1, random_state=seed + i).fit(Z) for i in range(restarts)]
    inertia = np.array([f.inertia_ for f in fits])
    best = int(np.argmin(inertia))
    near = np.flatnonzero(inertia <= inertia[best] * (1 + tolerance))
    aris = [adjusted_rand_score(labels, fits[i].labels_) for i in near]
    out = {name: float(_SCORERS[name](labels, fits[best].labels_)) for name in METRICS}
    out.update(ari_min=float(min(aris)), ari_max=float(max(aris)), near_ties=len(near))
    return out


def knn_accuracy(Z: np.ndarray, labels: np.ndarray, groups: np.ndarray, k: int = 5) -> float:
    """Leave-one-trajectory-out accuracy of a ``k``-nearest-neighbour vote for the setting.

    Every context is classified by the labels of its ``k`` nearest contexts (Euclidean, raw
    ẑ) among those of *other* trajectories (``groups``), so a context cannot be recognised by
    its own episode's neighbours: only by episodes of the same setting. The vote's ties go to
    the label of the nearest tied neighbour. Unlike a K-means score it moves by one context
    at a time as the contexts move (no jump between clustering solutions); chance is about one
    over the number of settings.

    Args:
        Z: ``[N, dz]`` contexts.
        labels: ``[N]`` true setting labels.
        groups: ``[N]`` trajectory of every context (at least two distinct).
        k: neighbours per vote.

    Returns:
        The fraction of contexts whose vote names their own setting, in [0, 1].
    """
    Z = _as_2d(Z)
    labels, groups = np.asarray(labels), np.asarray(groups)
    if labels.shape != (len(Z),) or groups.shape != (len(Z),):
        raise ValueError(f"labels and groups must have shape ({len(Z)},)")
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    if len(np.unique(groups)) < 2:
        raise ValueError("knn_accuracy needs contexts from at least two trajectories")
    sq = (Z**2).sum(axis=1)
    d = sq[:, None] + sq[None, :] - 2.0 * Z @ Z.T
    d[groups[:, None] == groups[None, :]] = np.inf
    k = min(k, int(np.isfinite(d).sum(axis=1).min()))
    nearest = np.argsort(d, axis=1, kind="stable")[:, :k]
    correct = 0
    for i, row in enumerate(nearest):
        votes = labels[row]
        values, counts = np.unique(votes, return_counts=True)
        tied = set(values[counts == counts.max()])
        winner = next(v for v in votes if v in tied)  # votes are in order of distance
        correct += bool(winner == labels[i])
    return correct / len(Z)


def silhouette(Z: np.ndarray, labels: np.ndarray) -> float:
    """Mean silhouette of the contexts grouped by their *true* setting (no clustering step),
    in [-1, 1]: how much closer a context lies to its own setting's contexts than to the
    nearest other setting's."""
    from sklearn.metrics import silhouette_score

    Z = _as_2d(Z)
    labels = np.asarray(labels)
    if len(np.unique(labels)) < 2:
        raise ValueError("silhouette needs at least two distinct labels")
    return float(silhouette_score(Z, labels))


def context_measures(
    Z: np.ndarray, labels: np.ndarray, groups: np.ndarray, restarts: int = 50, seed: int = 0
) -> dict:
    """The measurement protocol's scores of one set of contexts: the primary measure
    ``knn_accuracy``, the ``silhouette`` by true setting, the paper's five K-means scores with
    ``restarts`` restarts and the ARI's spread over near-ties (:func:`kmeans_solutions`), and
    ``chance``, the kNN accuracy of a guess (one over the number of settings)."""
    n_labels = len(np.unique(labels))
    out = {
        "knn_accuracy": knn_accuracy(Z, labels, groups),
        "silhouette": silhouette(Z, labels),
        "chance": 1.0 / n_labels,
    }
    out.update(kmeans_solutions(Z, labels, restarts=restarts, seed=seed))
    return out
