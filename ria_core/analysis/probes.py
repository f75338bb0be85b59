"""Ground-truth probes of the learned contexts ẑ (beyond the paper).

The paper judges ẑ by K-means scores and pictures. With the true parameters at hand, three more
direct questions can be asked:

* :func:`probe_r2`: how much of each true parameter a *linear* read-out of ẑ recovers on held-out
  data (a ẑ that clusters well can still order the environments arbitrarily);
* :func:`distance_rank_correlation`: whether a distance between contexts (e.g. the ACDE of the
  intervention module) grows with the distance between the true parameters;
* :func:`variance_decomposition`: how much of ẑ's variance is explained by the environment, how
  much by the trajectory within the environment and how much varies inside a trajectory; the
  last two shares are the "redundant information" the relational head is meant to remove.
* :func:`pair_auroc`: how well a pairwise score separates same- from different-environment pairs.

Two helpers split a pairwise matrix the way the chapters read it: :func:`pair_masks` (pairs of
one trajectory, of one setting, of different settings) and :func:`block_means` (its mean over
every pair of groups, e.g. of trajectories).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
from scipy.spatial.distance import pdist
from scipy.stats import spearmanr
from sklearn.linear_model import RidgeCV
from sklearn.metrics import r2_score, roc_auc_score
from sklearn.model_selection import KFold, PredefinedSplit, cross_val_predict
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

_ALPHAS = np.logspace(-4, 4, 17)


def probe_r2(
    Z: np.ndarray,
    params: np.ndarray,
    param_names: Sequence[str],
    groups: np.ndarray | None = None,
    seed: int = 0,
    log: bool = True,
    n_splits: int = 5,
) -> dict[str, float]:
    """Held-out R² of a linear ridge probe from ẑ to each true parameter.

    For each parameter a pipeline ``StandardScaler -> RidgeCV`` is fitted on the training folds
    only (the scaler too, so nothing of the held-out fold leaks through the standardisation), and
    R² is computed once over the pooled out-of-fold predictions of all ``N`` rows. Pooling keeps
    R² meaningful when a fold holds few environments (per-fold R² divides by a fold's own,
    possibly tiny, parameter variance). RidgeCV picks its penalty inside each training fold.

    Rows of one trajectory share their parameters and usually have near-identical ẑ, so a random
    split lets the probe memorise trajectories. Pass ``groups`` (e.g. trajectory ids, or
    environment ids for the strictest test: unseen settings) and whole groups are assigned to
    folds: the distinct groups are shuffled with ``seed`` and dealt round-robin to
    ``min(n_splits, n_groups)`` folds, so no group is on both sides of a split.

    Args:
        Z: ``[N, dz]`` contexts.
        params: ``[N, p]`` true parameters of each row's environment (``[N]`` if ``p == 1``).
        param_names: ``p`` names, the keys of the result.
        groups: ``[N]`` group id of every row, or ``None`` for a shuffled K-fold split.
        seed: shuffling of rows (no groups) or of groups into folds.
        log: probe ``log(param)`` (the settings are spread on a multiplicative scale, e.g. mass
            0.2 ... 1.8). A column with a non-positive value is probed unlogged, with a warning.
        n_splits: number of folds.

    Returns:
        ``{name: R²}``. R² is 1 for a perfect read-out, about 0 for one no better than the mean and
        negative for a worse one. NaN (documented, not an error) when the parameter is constant
        over the rows (R² is undefined: there is no variance to explain) or when fewer than two
        groups are given (no split can keep groups apart).
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim == 1:
        Z = Z[:, None]
    n = len(Z)
    P = np.asarray(params, dtype=float).reshape(n, -1)
    names = list(param_names)
    if len(names) != P.shape[1]:
        raise ValueError(f"{len(names)} param_names for {P.shape[1]} parameter columns")

    if groups is None:
        cv = KFold(n_splits=min(n_splits, n), shuffle=True, random_state=seed)
    else:
        groups = np.asarray(groups)
        if groups.shape != (n,):
            raise ValueError(f"groups must have shape ({n},), got {groups.shape}")
        uniq, inverse = np.unique(groups, return_inverse=True)
        if len(uniq) < 2:
            return {name: float("nan") for name in names}
        folds_of_group = np.random.default_rng(seed).permutation(len(uniq)) % min(
            n_splits, len(uniq)
        )
        cv = PredefinedSplit(folds_of_group[inverse])

    out: dict[str, float] = {}
    for j, name in enumerate(names):
        y = P[:, j]
        if log:
            if np.all(y > 0):
                y = np.log(y)
            else:
                warnings.warn(
                    f"parameter {name!r} has non-positive values; probing it without log",
                    stacklevel=2,
                )
        if np.ptp(y) <= 1e-12 * max(1.0, np.abs(y).max()):
            out[name] = float("nan")  # constant target: R² undefined
            continue
        model = make_pipeline(StandardScaler(), RidgeCV(alphas=_ALPHAS))
        pred = cross_val_predict(model, Z, y, cv=cv)
        out[name] = float(r2_score(y, pred))
    return out


def param_matrix(params: np.ndarray, n: int, log: bool) -> np.ndarray:
    """``params`` of ``n`` contexts as a float matrix ``[n, P]``, log-scaled with ``log`` (the
    factors are multiplicative: 0.5 and 2 are as far from 1)."""
    P = np.asarray(params, dtype=float).reshape(n, -1)
    if log:
        if np.any(P <= 0):
            raise ValueError("log=True needs positive params (parameters); pass log=False")
        P = np.log(P)
    return P


def distance_rank_correlation(d: np.ndarray, params: np.ndarray, log: bool = True) -> float:
    """Spearman correlation between context distances and true-parameter distances.

    Only the strict upper triangle of ``d`` is used (each unordered pair once, no self-pairs);
    for an asymmetric ``d`` that means ``d[i, j]`` with ``i < j``. The parameter distance is the
    Euclidean distance between the (log) parameter vectors, so a 10 % change in mass counts the
    same at any mass when ``log=True``.

    Args:
        d: ``[N, N]`` distances between contexts (e.g. ACDE, or ``1 - w``).
        params: ``[N, p]`` true parameters of each context's environment (``[N]`` if ``p == 1``).
        log: compare log-parameters (all parameters must then be positive).

    Returns:
        Spearman's rho in [-1, 1]: 1 when ``d`` is any increasing function of the parameter
        distance. NaN when either side is constant (e.g. all contexts from one setting).
    """
    d = np.asarray(d, dtype=float)
    n = d.shape[0]
    if d.shape != (n, n):
        raise ValueError(f"d must be square [N, N], got {d.shape}")
    P = param_matrix(params, n, log)
    iu = np.triu_indices(n, k=1)
    # pdist's condensed order is row-major over i < j, the same order as triu_indices.
    dp = pdist(P)
    dz = d[iu]
    if np.ptp(dz) == 0 or np.ptp(dp) == 0:
        return float("nan")
    rho = spearmanr(dz, dp)[0]
    return float(rho)


def variance_decomposition(
    Z: np.ndarray, env_ids: np.ndarray, traj_ids: np.ndarray
) -> dict[str, float]:
    """Split ẑ's total variance into environment, trajectory and within-trajectory shares.

    With sums of squares over all dimensions (``SS = sum ||z - mean||²``) the nested-ANOVA identity
    ``SS_total = SS_env + SS_traj + SS_residual`` holds exactly:

    * ``env``: ``sum_e n_e ||mean_e - mean||²``, the part the environment explains;
    * ``traj``: ``sum_t n_t ||mean_t - mean_env(t)||²``, trajectories of one environment differing;
    * ``residual``: ``sum_i ||z_i - mean_traj(i)||²``, ẑ moving within one trajectory (the history
      window changes, the environment does not).

    ``traj + residual`` is the variation not explained by the environment, the paper's "redundant
    information". A trajectory is the pair ``(env_id, traj_id)``, so trajectory ids may restart
    in every environment (episode 0, 1, ... per setting).

    Args:
        Z: ``[N, dz]`` contexts.
        env_ids: ``[N]`` environment (setting) of every row.
        traj_ids: ``[N]`` trajectory of every row.

    Returns:
        ``{"env", "traj", "residual"}``, shares of the total that sum to 1; all NaN when ẑ is
        constant (no variance to share).
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim == 1:
        Z = Z[:, None]
    n = len(Z)
    env_ids = np.asarray(env_ids)
    traj_ids = np.asarray(traj_ids)
    if env_ids.shape != (n,) or traj_ids.shape != (n,):
        raise ValueError(f"env_ids and traj_ids must have shape ({n},)")
    _, env = np.unique(env_ids, return_inverse=True)
    _, traj = np.unique(np.stack([env, _codes(traj_ids)], axis=1), axis=0, return_inverse=True)
    traj = traj.ravel()

    mean = Z.mean(axis=0)
    env_mean = _group_means(Z, env)[env]
    traj_mean = _group_means(Z, traj)[traj]
    ss_total = float(((Z - mean) ** 2).sum())
    if ss_total <= 0:
        return {"env": float("nan"), "traj": float("nan"), "residual": float("nan")}
    ss_env = float(((env_mean - mean) ** 2).sum())
    ss_traj = float(((traj_mean - env_mean) ** 2).sum())
    ss_res = float(((Z - traj_mean) ** 2).sum())
    # The three parts add to ss_total up to rounding; divide by their sum so the shares add to 1.
    total = ss_env + ss_traj + ss_res
    return {"env": ss_env / total, "traj": ss_traj / total, "residual": ss_res / total}


def pair_auroc(scores: np.ndarray, same_env: np.ndarray) -> float:
    """AUROC of a pairwise score for telling same-environment pairs from different ones.

    The probability that a random same-environment pair scores higher than a random
    different-environment pair (0.5: no separation). Off-diagonal entries only.

    Args:
        scores: ``[N, N]`` pairwise score (relational-head sigmoid, or similarity ``w``).
        same_env: ``[N, N]`` boolean, ``True`` where rows ``i`` and ``j`` share an environment.

    Returns:
        AUROC in [0, 1]; NaN when only one kind of pair is present.
    """
    scores = np.asarray(scores, dtype=float)
    same_env = np.asarray(same_env, dtype=bool)
    off = ~np.eye(len(scores), dtype=bool)
    y, s = same_env[off], scores[off]
    if y.all() or not y.any():
        return float("nan")
    return float(roc_auc_score(y, s))


def _codes(x: np.ndarray) -> np.ndarray:
    return np.unique(x, return_inverse=True)[1].ravel()


def _group_means(Z: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``[G, dz]`` mean of ``Z`` over the rows of each group code ``0 .. G-1``."""
    counts = np.bincount(codes)
    sums = np.zeros((len(counts), Z.shape[1]))
    np.add.at(sums, codes, Z)
    return sums / counts[:, None]


PAIR_KINDS: tuple[str, ...] = (
    "same trajectory",
    "same setting, other trajectory",
    "different settings",
)
"""The three kinds of pairs of contexts, from the tightest to the loosest relation."""


def pair_masks(traj_ids: np.ndarray, env_ids: np.ndarray) -> dict[str, np.ndarray]:
    """Boolean masks of the three kinds of pairs of rows, without the self-pairs ``(i, i)``.

    The kinds of :data:`PAIR_KINDS`: two rows of one trajectory; two rows of one setting
    from different trajectories; two rows of different settings. Together the three cover
    every off-diagonal pair exactly once. A trajectory is identified by its id alone, so give
    ids that are unique over the whole batch (not episode numbers restarting per setting).

    Args:
        traj_ids: ``[N]`` trajectory of every row.
        env_ids: ``[N]`` setting (environment) of every row.

    Returns:
        ``{kind: [N, N] bool}`` in the order of :data:`PAIR_KINDS`; a mask may be all False
        (e.g. no two trajectories of the batch share a setting).
    """
    traj_ids = np.asarray(traj_ids)
    env_ids = np.asarray(env_ids)
    n = len(traj_ids)
    if traj_ids.shape != (n,) or env_ids.shape != (n,):
        raise ValueError(
            f"traj_ids and env_ids must both be [N], got {traj_ids.shape} and {env_ids.shape}"
        )
    same_traj = traj_ids[:, None] == traj_ids[None, :]
    same_env = env_ids[:, None] == env_ids[None, :]
    if np.any(same_traj & ~same_env):
        raise ValueError("a trajectory id occurs with two different env_ids")
    off = ~np.eye(n, dtype=bool)
    return dict(zip(PAIR_KINDS, (same_traj & off, same_env & ~same_traj, ~same_env), strict=True))


def block_means(d: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of a pairwise matrix over every pair of groups (e.g. of trajectories).

    Entry ``[p, q]`` is the mean of ``d[i, j]`` over the rows ``i`` of group ``p`` and ``j``
    of group ``q``, with ``i != j``: on the diagonal the zero self-distances ``d[i, i]`` are
    left out, so a diagonal entry is the mean distance between two *different* rows of one
    group.

    Args:
        d: ``[N, N]`` pairwise values (e.g. the ACDE matrix).
        groups: ``[N]`` group of every row.

    Returns:
        ``(means, labels)``: ``means [G, G]`` over the ``G`` distinct groups, in the sorted
        order of ``labels [G]`` (``np.unique(groups)``). A diagonal entry is NaN for a group
        of one row (it has no pair of different rows).
    """
    d = np.asarray(d, dtype=float)
    groups = np.asarray(groups)
    n = len(groups)
    if d.shape != (n, n) or groups.shape != (n,):
        raise ValueError(f"d must be [N, N] and groups [N], got {d.shape} and {groups.shape}")
    labels, codes = np.unique(groups, return_inverse=True)
    codes = codes.ravel()
    one_hot = np.eye(len(labels))[codes]  # [N, G]
    off = ~np.eye(n, dtype=bool)
    sums = one_hot.T @ np.where(off, d, 0.0) @ one_hot  # [G, G] sums over i != j
    counts = one_hot.T @ off.astype(float) @ one_hot  # [G, G] number of such pairs
    with np.errstate(invalid="ignore", divide="ignore"):
        means = sums / counts
    return means, labels
