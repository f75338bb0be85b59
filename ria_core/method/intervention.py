"""The intervention of Sec. 3.4: causal-effect distances between contexts and their similarity.

For a batch of S states (with actions) and B contexts, the average controlled direct effect
(ACDE, eq. 5) of switching the context from z_j to z_k is, with f's predicted mean mu,

    ``d[j, k] = mean_i mean_dims |mu(s_i, a_i, z_j) - mu(s_i, a_i, z_k)|``,

an L1 distance in the model's (normalised) output space. It is symmetric with a zero diagonal.
Minimised over same-trajectory pairs it is the dist loss; mapped through
:func:`similarity_weights` it gives the soft targets w of eq. 6.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
from torch import Tensor

MeanFn = Callable[[Tensor, Tensor, Tensor], Tensor]
"""``mean_fn(obs [N, ds], act [N, da], z [N, dz]) -> mean [N, d]``, row by row."""

Generator = torch.Generator | np.random.Generator
"""A random generator for the state and member subsets: torch's (the trainer's) or numpy's
(the analysis draws its states with numpy, and keeps doing so, so its stored results stay)."""


class PairwiseMeanModel(Protocol):
    """What the ACDE needs from a dynamics model
    (:class:`ria_core.method.dynamics.ContextualDynamics` provides it)."""

    ensemble_size: int
    """Number of ensemble members E."""

    def pairwise_mean(
        self, obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """f's mean for every (state i, context j): ``obs [S, ds], act [S, da], z [B, dz] ->
        [E, S, B, ds]`` (``[M, S, B, ds]`` for the ``M`` member indices ``members``)."""
        ...

    def backward_pairwise_mean(
        self, next_obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """The same for the backward model b(s', a, z): ``[E, S, B, ds]``."""
        ...


def pairwise_l1(mu: Tensor) -> Tensor:
    """ACDE distances from precomputed means.

    Args:
        mu: ``[..., S, B, d]``, the mean for state i (dim -3) under context j (dim -2); e.g.
            ``GaussianEnsemble.pairwise_mean`` output, whose leading dim is the member.

    Returns:
        ``[..., B, B]``, ``out[..., j, k] = mean_i mean_d |mu[..., i, j] - mu[..., i, k]|``.

    Memory: ``torch.cdist(p=1)`` per state builds ``[..., S, B, B]`` and never the
    ``[..., S, B, B, d]`` difference tensor of the naive broadcast (a factor d less; d = 17 for
    HalfCheetah). Its backward is exact (``sign`` of the differences, 0 at ties, as ``abs``).
    """
    if mu.dim() < 3:
        raise ValueError(f"mu must have shape [..., S, B, d], got {tuple(mu.shape)}")
    if not mu.is_floating_point():
        raise TypeError(f"mu must be a floating-point tensor, got {mu.dtype}")
    dist = torch.cdist(mu, mu, p=1.0).mean(dim=-3) / mu.shape[-1]
    # The mean over states can round (j, k) and (k, j) differently (vectorised reduction lanes);
    # averaging with the transpose makes the result exactly symmetric at no cost in accuracy.
    return 0.5 * (dist + dist.mT)


def pairwise_l1_at(mu: Tensor, rows: Tensor, cols: Tensor) -> Tensor:
    """The ACDE distances of chosen pairs only: ``out[..., p] = pairwise_l1(mu)[..., rows[p],
    cols[p]]`` (up to float rounding), without the other B^2 - P pairs.

    The dist loss needs gradients only through the same-trajectory pairs, a few percent of
    all pairs; the full matrix for the weights w needs none. Splitting the two saves the
    backward of :func:`pairwise_l1` over the whole B x B matrix.

    Args:
        mu: ``[..., S, B, d]`` as for :func:`pairwise_l1`.
        rows, cols: ``[P]`` integer context indices of the pairs.

    Returns:
        ``[..., P]``.
    """
    if mu.dim() < 3:
        raise ValueError(f"mu must have shape [..., S, B, d], got {tuple(mu.shape)}")
    if rows.shape != cols.shape or rows.dim() != 1:
        raise ValueError(
            f"rows and cols must be [P] index tensors, got {tuple(rows.shape)}, {tuple(cols.shape)}"
        )
    diff = mu.index_select(-2, rows) - mu.index_select(-2, cols)  # [..., S, P, d]
    return diff.abs().mean(dim=(-3, -1))


def acde(
    mean_fn: MeanFn,
    obs: Tensor,
    act: Tensor,
    z: Tensor,
    n_states: int | None = None,
    generator: torch.Generator | None = None,
) -> Tensor:
    """The ACDE matrix (eq. 5) between all pairs of a batch of contexts.

    ``mean_fn`` is called ONCE, on all S x B (state, context) rows (row ``i * B + j`` holds
    state i and context j); no Python loop over pairs. Gradients flow to ``z`` and to
    whatever ``mean_fn`` depends on (the dist loss needs both).

    Args:
        mean_fn: ``(obs [N, ds], act [N, da], z [N, dz]) -> mean [N, d]``.
        obs: ``[S, ds]`` states s_i, drawn from the data (the paper uses the mini-batch).
        act: ``[S, da]`` actions a_i.
        z: ``[B, dz]`` contexts.
        n_states: if given, average over a random subset of this many of the S states, drawn
            without replacement: an unbiased estimate of the full average at n_states / S of
            the cost.
        generator: random generator for that subset (for reproducibility).

    Returns:
        d: ``[B, B]``, symmetric, zero diagonal.
    """
    if obs.dim() != 2 or act.dim() != 2 or z.dim() != 2:
        raise ValueError(
            "need obs [S, ds], act [S, da], z [B, dz], got "
            f"obs {tuple(obs.shape)}, act {tuple(act.shape)}, z {tuple(z.shape)}"
        )
    if obs.shape[0] != act.shape[0]:
        raise ValueError(
            f"obs and act need the same S, got obs {tuple(obs.shape)}, act {tuple(act.shape)}"
        )
    n_total = obs.shape[0]
    if n_states is not None:
        if not 1 <= n_states <= n_total:
            raise ValueError(f"n_states must be in [1, S={n_total}], got {n_states}")
        idx = draw_subset(n_total, n_states, generator, obs.device)
        if idx is not None:
            obs, act = obs[idx], act[idx]
    n_obs, n_ctx = obs.shape[0], z.shape[0]
    obs_rows = obs.unsqueeze(1).expand(-1, n_ctx, -1).reshape(n_obs * n_ctx, -1)
    act_rows = act.unsqueeze(1).expand(-1, n_ctx, -1).reshape(n_obs * n_ctx, -1)
    z_rows = z.unsqueeze(0).expand(n_obs, -1, -1).reshape(n_obs * n_ctx, -1)
    mean = mean_fn(obs_rows, act_rows, z_rows)
    if mean.dim() != 2 or mean.shape[0] != n_obs * n_ctx:
        raise ValueError(
            f"mean_fn must return [N={n_obs * n_ctx}, d] for N input rows, got {tuple(mean.shape)}"
        )
    return pairwise_l1(mean.reshape(n_obs, n_ctx, -1))


def draw_subset(
    n: int, k: int | None, generator: Generator | None, device: torch.device | str
) -> Tensor | None:
    """``k`` of ``n`` indices drawn without replacement, in random order, on ``device``; None
    (keep all ``n``, in order) when ``k`` is None or ``k >= n``.

    Every random subset of the ACDE (its states, its ensemble members) is drawn here, so one
    seed gives one subset whoever asks. A torch generator draws ``torch.randperm(n)[:k]`` on
    the generator's device (the global torch stream without one); a numpy generator draws
    ``generator.choice(n, size=k, replace=False)``.
    """
    if k is None or k >= n:
        return None
    if k < 1:
        raise ValueError(f"a subset needs at least 1 of the {n} rows, got k={k}")
    if isinstance(generator, np.random.Generator):
        return torch.as_tensor(generator.choice(n, size=k, replace=False), device=device)
    on = generator.device if generator is not None else device
    return torch.randperm(n, generator=generator, device=on)[:k].to(device)


@dataclass
class ACDEGrid:
    """A model's predicted means for every (state i, context j) pair of a batch, at a subset of
    its states and ensemble members: what every ACDE of the batch is computed from.

    Built by :func:`acde_grid`. The trainer reads both the whole matrix (for the weights w,
    without gradient) and a few pairs of it (for the dist loss, with gradient).
    """

    mean: Tensor
    """``[E', S', B, d]``: the mean of member e (of the E' in use) for state i (of the S' in
    use) under context j."""
    states: Tensor | None
    """``[S']`` the rows of the given states in use, or None: all, in order."""
    members: Tensor | None
    """``[E']`` the ensemble members in use, or None: all."""

    def matrix(self) -> Tensor:
        """The ACDE matrix ``[B, B]`` (eq. 5) as the ensemble sees it: each member's ACDE
        (:func:`pairwise_l1`), averaged over the members in use."""
        return pairwise_l1(self.mean).mean(dim=0)

    def at(self, rows: Tensor, cols: Tensor) -> Tensor:
        """``[P]``: ``matrix()[rows[p], cols[p]]`` (up to float rounding), computed for those
        pairs only (:func:`pairwise_l1_at`)."""
        return pairwise_l1_at(self.mean, rows, cols).mean(dim=0)


def acde_grid(
    model: PairwiseMeanModel,
    obs: Tensor,
    act: Tensor,
    z: Tensor,
    *,
    states: int | Tensor | None = None,
    members: int | Tensor | None = None,
    generator: Generator | None = None,
    backward: bool = False,
) -> ACDEGrid:
    """The model's means for every (state, context) pair, at a random subset of the states and
    of the ensemble members.

    The states are drawn first, then the members (:func:`draw_subset`), each only when fewer
    than all are asked for, so a run's random stream does not depend on whether it subsamples.

    Args:
        model: see :class:`PairwiseMeanModel`.
        obs: ``[S, ds]`` states s_i (for ``backward``: the next states s'_i).
        act: ``[S, da]`` actions a_i.
        z: ``[B, dz]`` contexts.
        states: how many of the S states to use (None: all), or ``[S']`` indices of them
            (e.g. another grid's ``states``, to measure at the same states).
        members: how many ensemble members to use (None: all), or ``[E']`` member indices.
        generator: random generator of the subsets.
        backward: measure the backward model b(s', a, z) instead of f.

    Returns:
        The :class:`ACDEGrid`; gradients flow to ``z`` and the model when grad mode is on.
    """
    if obs.dim() != 2 or act.dim() != 2 or z.dim() != 2 or len(obs) != len(act):
        raise ValueError(
            "need obs [S, ds], act [S, da] (the same S) and z [B, dz], got "
            f"obs {tuple(obs.shape)}, act {tuple(act.shape)}, z {tuple(z.shape)}"
        )
    if not isinstance(states, Tensor):
        states = draw_subset(len(obs), states, generator, obs.device)
    if not isinstance(members, Tensor):
        members = draw_subset(model.ensemble_size, members, generator, obs.device)
    if states is not None:
        obs, act = obs[states], act[states]
    pairwise = model.backward_pairwise_mean if backward else model.pairwise_mean
    return ACDEGrid(pairwise(obs, act, z, members), states, members)


def acde_matrix(
    model: PairwiseMeanModel,
    obs: Tensor,
    act: Tensor,
    z: Tensor,
    *,
    states: int | Tensor | None = None,
    members: int | Tensor | None = None,
    generator: Generator | None = None,
) -> Tensor:
    """The ACDE matrix ``[B, B]`` (eq. 5) of a model, as the trainer and the analysis use it.

    Each ensemble member's ACDE between every pair of the contexts ``z [B, dz]``, over the
    states ``obs [S, ds]`` (with ``act [S, da]``), averaged over the members: the distance as
    the ensemble sees it. :func:`acde` on one member's mean function gives that member's
    matrix; on the ensemble's mean (``model.mean_fn``) it gives the ACDE of the mean
    prediction, which is smaller (averaging the members first cancels part of their effects).

    Arguments as :func:`acde_grid`: ``states`` and ``members`` subsample at random.

    Returns:
        ``[B, B]``, symmetric, zero diagonal.
    """
    grid = acde_grid(model, obs, act, z, states=states, members=members, generator=generator)
    return grid.matrix()


def similarity_weights(d: Tensor, beta: float = 0.6) -> Tensor:
    """Map ACDE distances to similarities ``w = exp(-d_norm / beta)``, with no gradient.

    ``d_norm = d / (std(d) + 1e-6)``, the std taken over all B x B entries (population std,
    correction 0), so that one beta suits tasks whose state sizes and scales differ (the paper
    says "normalize d with batch variance"; dividing by the std is what makes d_norm scale-free).
    The result is detached: the paper treats w as a constant target.

    Args:
        d: ``[B, B]`` distances (``[..., B, B]`` works too: std per trailing B x B matrix).
        beta: temperature, > 0 (0.6 in the paper); smaller beta, sharper similarities.

    Returns:
        w: ``[B, B]`` in (0, 1], 1 where d is 0 (mathematically; an extreme outlier distance
        can underflow to exactly 0 in floating point).
    """
    try:
        beta_value = float(beta)
    except (TypeError, ValueError):
        beta_value = math.nan
    if not (math.isfinite(beta_value) and beta_value > 0):
        raise ValueError(f"beta must be a finite number > 0, got {beta!r}")
    if d.dim() < 2 or d.shape[-1] != d.shape[-2]:
        raise ValueError(f"d must have shape [B, B], got {tuple(d.shape)}")
    with torch.no_grad():
        d = d.detach()
        std = d.std(dim=(-2, -1), keepdim=True, correction=0)
        return torch.exp(-(d / (std + 1e-6)) / beta_value)
