"""The scores of one run's contexts: how well they cluster by setting (the primary measure and
the paper's five metrics), what the linear probes recover, the ACDE distances and similarity
weights w between them, and how well w and the relational head tell same-environment pairs from
different ones. :func:`context_report` gathers them all;
:func:`ria_core.experiment.runs.analyse_run` writes them, with the figures, into a run folder (``ria
analyse``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from ria_core import paper
from ria_core.analysis.clustering import cluster_scores, context_measures
from ria_core.analysis.contexts import (
    Contexts,
)
from ria_core.analysis.probes import (
    distance_rank_correlation,
    pair_auroc,
    probe_r2,
    variance_decomposition,
)
from ria_core.method.intervention import acde_matrix, similarity_weights


@torch.no_grad()
def context_distances(result, Z: np.ndarray, n_states: int = 64, seed: int = 0) -> np.ndarray:
    """ACDE distances ``[N, N]`` between contexts ``Z [N, dz]``, averaged over ``n_states``
    training states and all ensemble members."""
    f = result.dataset.flat
    device = result.model.in_norm.mean.device
    obs = torch.as_tensor(f["obs"], device=device)
    act = torch.as_tensor(f["act"], device=device)
    z = torch.as_tensor(Z, dtype=torch.float32, device=device)
    # A numpy generator: the states the stored analyses were computed at.
    rng = np.random.default_rng(seed)
    d = acde_matrix(result.model, obs, act, z, states=n_states, generator=rng)
    return d.cpu().numpy()


@torch.no_grad()
def head_scores(result, Z: np.ndarray) -> np.ndarray | None:
    """``[N, N]`` sigmoid scores of the relational head on every pair (None without a head)."""
    head = result.model.head
    if head is None:
        return None
    z = torch.as_tensor(Z, dtype=torch.float32, device=result.model.in_norm.mean.device)
    return torch.sigmoid(head.pairwise_logits(z)).cpu().numpy()


def anchor_label(contexts: Contexts) -> int:
    """The training setting closest to the nominal parameters (all 1), used as the anchor.

    Closeness is the summed ``|log p|``. A zero-valued parameter (cripple_halfcheetah's joint
    index) is infinitely far, so there the anchor is the setting whose values are closest to 1
    among those without a zero.
    """
    train = ~contexts.is_test
    with np.errstate(divide="ignore"):
        dist = np.abs(np.log(contexts.params[train])).sum(axis=1)
    return int(contexts.labels[train][np.argmin(dist)])


def pair_matrices(
    result, Z: np.ndarray, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(d, w, scores)`` of contexts ``Z [N, dz]``, each ``[N, N]``: the ACDE distances
    (:func:`context_distances`), their similarity weights, and the relational head's scores
    (None without a head)."""
    d = context_distances(result, Z, seed=seed)
    w = similarity_weights(torch.as_tensor(d, device="cpu")).cpu().numpy()
    return d, w, head_scores(result, Z)


CLUSTER_METRICS_ORDER = ("homogeneity", "completeness", "v_measure", "ari", "ami")


def context_splits(contexts: Contexts) -> dict[str, np.ndarray]:
    """``{"train", "test", "both"}`` -> row masks of ``contexts``, for the sets with at least
    two settings (each is scored alone; "both" pools training and test settings)."""
    masks = {
        "train": ~contexts.is_test,
        "test": contexts.is_test,
        "both": np.ones(len(contexts), dtype=bool),
    }
    return {k: m for k, m in masks.items() if len(np.unique(contexts.labels[m])) > 1}


def paper_figure_contexts(
    contexts: Contexts, env: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(Z, labels, traj_ids)`` of the paper's t-SNE figures, or None for a family without
    one: the training settings' contexts and those of the test settings whose mass is one of
    the figure's two test masses (:data:`ria_core.paper.FIGURE_TEST_MASSES`), labelled by
    *mass alone* (the figures colour by mass)."""
    masses = paper.FIGURE_TEST_MASSES.get(env)
    if masses is None or "mass" not in contexts.param_names:
        return None
    mass = contexts.setting_values("mass")
    keep = ~contexts.is_test | np.isin(np.round(mass, 6), np.round(masses, 6))
    if not (contexts.is_test & keep).any():
        return None
    _, labels = np.unique(np.round(mass[keep], 6), return_inverse=True)
    return contexts.Z[keep], labels, contexts.traj_ids[keep]


def context_report(
    result,
    contexts: Contexts,
    seed: int = 0,
    pairs: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None = None,
) -> dict[str, Any]:
    """Every score of the analysis, for contexts collected from ``result``'s model.

    ``pairs`` is :func:`pair_matrices` of the same contexts and seed, when the caller has it
    already (the ACDE matrix is the costly part); by default it is computed here.
    """
    Z, labels, params = contexts
    train, test = ~contexts.is_test, contexts.is_test
    out: dict[str, Any] = {"n_contexts": len(Z), "settings": contexts.names}
    if result.config.measurement == "balanced":
        # The primary measure and the paper's five scores (best of many K-means restarts, with
        # the ARI's spread over near-ties) for each set of contexts.
        out["measurement"] = "balanced"
        restarts = result.config.kmeans_restarts
        out["measures"] = {
            split: context_measures(Z[mask], labels[mask], contexts.traj_ids[mask], restarts, seed)
            for split, mask in context_splits(contexts).items()
        }
        figure = paper_figure_contexts(contexts, result.config.env)
        if figure is not None:
            out["measures"]["paper_figure"] = context_measures(*figure, restarts, seed)
        out["clustering"] = {
            split: {k: m[k] for k in (*CLUSTER_METRICS_ORDER, "ari_min", "ari_max", "near_ties")}
            for split, m in out["measures"].items()
            if split != "paper_figure"
        }
    else:
        out["clustering"] = {"both": cluster_scores(Z, labels, seed)}
        if train.any() and len(np.unique(labels[train])) > 1:
            out["clustering"]["train"] = cluster_scores(Z[train], labels[train], seed)
        if test.any() and len(np.unique(labels[test])) > 1:
            out["clustering"]["test"] = cluster_scores(Z[test], labels[test], seed)
    out["probe_r2"] = probe_r2(Z, params, contexts.param_names, groups=contexts.traj_ids, seed=seed)
    d, w, scores = pairs if pairs is not None else pair_matrices(result, Z, seed)
    # Log distances suit scale parameters (mass, length); a family with a zero-valued parameter
    # (cripple_halfcheetah's joint index) is compared unlogged.
    out["acde_param_spearman"] = distance_rank_correlation(d, params, log=bool((params > 0).all()))
    out["variance"] = variance_decomposition(Z, labels, contexts.traj_ids)
    same_env = labels[:, None] == labels[None, :]
    out["w_auroc"] = pair_auroc(w, same_env)
    out["head_auroc"] = None if scores is None else pair_auroc(scores, same_env)
    return out
