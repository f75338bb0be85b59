"""The paper's objective on one batch: one function per term, weighted and summed.

Per gradient step (the inner loop of Algorithm 1), for a batch of B samples, each with its
history window tau_{t-k:t-1} and its future segment of M = ``config.future_length``
transitions t ... t+M-1 (each predicted one step from its true state with the one z of the
window):

* prediction (``nll`` in ``losses.csv``), eq. 1: :func:`prediction_term`;
* PETS' regulariser (``reg``; Chua et al. 2018): :func:`regularization_term`;
* relation (``relation``), eq. 2, or eq. 6 weighted by the ACDE: :func:`relation_term`;
* dist (``dist``), Sec. 3.4, the ACDE of eq. 5 between contexts of one trajectory:
  :func:`dist_term`;
* backward (``backward``; CaDM, Lee et al. 2020): :func:`backward_term`.

:func:`compute_losses` computes the terms a method uses
(:class:`ria_core.method.methods.MethodSpec`), weights them (:func:`loss_weights`) and sums them
into ``"total"``. The ACDE behind the relation and dist terms is computed once per step, by
:func:`ria_core.method.intervention.acde_grid`."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from ria_core.method.config import Config
from ria_core.method.data import Batch
from ria_core.method.dynamics import DynamicsModel
from ria_core.method.intervention import ACDEGrid, acde_grid, similarity_weights
from ria_core.method.losses import dist_loss, gaussian_nll, relation_loss
from ria_core.method.methods import MethodSpec
from ria_core.method.tmcl import tmcl_loss

LOSS_TERMS = ("total", "nll", "relation", "dist", "backward", "reg", "acde_all")
"""Columns of ``losses.csv`` besides iteration/epoch (terms a method does not use are 0).
``acde_all`` is a diagnostic, not a loss: the mean ACDE over all pairs i != j of the batch
(methods with the intervention only), the scale against which the dist loss is small or large:
f starts out almost blind to z, so every ACDE, the dist loss included, grows as f learns to
use z."""


@dataclass
class FutureRows:
    """The B*M transitions of a batch's future segments (``[B*M, .]``, sample by sample), each
    with the context of its sample's window: the rows every prediction term is computed on."""

    obs: Tensor
    """``[B*M, ds]``."""
    act: Tensor
    """``[B*M, da]``."""
    next_obs: Tensor
    """``[B*M, ds]``."""
    z: Tensor | None
    """``[B*M, dz]``: each sample's z, repeated over its M transitions (None: no context)."""
    target: Tensor
    """``[B*M, ds]``: the normalised state difference f predicts."""
    segments: Tensor
    """``[B*M]``: each row's trajectory in the batch (TMCL shares segments out between heads)."""


def future_rows(model: DynamicsModel, batch: Batch, z: Tensor | None) -> FutureRows:
    """The :class:`FutureRows` of ``batch`` for its contexts ``z [B, dz]``.

    With M = 1 these are the batch's own transitions and every term is the one-step objective.
    """
    m = batch.future_length
    obs, act, next_obs = batch.future_rows()  # [B*M, .]
    # With M = 1, z itself, so that the autograd graph (and the order in which z's gradients
    # are summed) is exactly the one-step objective's.
    z_rows = z if z is None or m == 1 else z.repeat_interleave(m, dim=0)
    return FutureRows(
        obs=obs,
        act=act,
        next_obs=next_obs,
        z=z_rows,
        target=model.target(obs, next_obs),
        segments=batch.traj.repeat_interleave(m, dim=0),
    )


# ---------------------------------------------------------------------- the terms
def prediction_term(
    model: DynamicsModel, rows: FutureRows, method: MethodSpec, warmup: bool = False
) -> Tensor:
    """The prediction loss, eq. 1: the ensemble's Gaussian NLL of every future transition
    (:func:`ria_core.method.losses.gaussian_nll`, averaged over members and rows). For a method
    with several prediction heads (TMCL), multiple-choice learning over the trajectory segments
    instead (:func:`ria_core.method.tmcl.tmcl_loss`: each segment teaches the head that predicts
    it best, every head during the ``warmup``)."""
    if method.n_heads > 1:
        mean_all, log_var_all = model.forward_all(rows.obs, rows.act, rows.z)  # [E, H, N, ds]
        return tmcl_loss(mean_all, log_var_all, rows.target, rows.segments, warmup)[0]
    mean, log_var = model(rows.obs, rows.act, rows.z)  # [E, N, ds]
    return gaussian_nll(mean, log_var, rows.target.unsqueeze(0).expand_as(mean))


def regularization_term(model: DynamicsModel) -> Tensor:
    """PETS' regulariser of f (weight decay and the log-variance bounds). PETS adds it to the
    NLL summed over members; ours is averaged over members, hence divided by E."""
    return model.regularization() / model.ensemble_size


def intervention_distances(
    model: DynamicsModel, grid: ACDEGrid, rows: FutureRows, z: Tensor, method: MethodSpec
) -> Tensor:
    """The ACDE matrix ``d [B, B]`` (eq. 5) behind the similarity weights w of eq. 6, with no
    gradient (w is a constant target): f's, or for ``method.backward_in_weights`` the mean of
    f's and the backward model's, measured at the same states and members."""
    with torch.no_grad():
        d = grid.matrix()
        if method.backward_in_weights:
            d_back = acde_grid(
                model,
                rows.next_obs,
                rows.act,
                z,
                states=grid.states,
                members=grid.members,
                backward=True,
            )
            d = 0.5 * (d + d_back.matrix())
    return d


def relation_term(
    model: DynamicsModel,
    z: Tensor,
    batch: Batch,
    method: MethodSpec,
    d: Tensor | None = None,
    beta: float = 0.6,
) -> Tensor:
    """The relation loss of the relational head on every pair of the batch's contexts ``z``,
    as the method's table row says (:class:`~ria_core.method.methods.MethodSpec`): positives
    ``method.relation_positives`` (same trajectory; the same environment for the oracle
    ``true_label``), and with ``method.relation_weighted`` the other pairs weighted by
    ``w = exp(-d / beta)`` from the ACDE ``d [B, B]`` (:func:`intervention_distances`): eq. 6;
    else eq. 2.
    """
    if method.relation_positives is None:
        raise ValueError(f"method {method.name!r} has no relation loss (relation='none')")
    logits = model.head.pairwise_logits(z)
    positives = batch.same(method.relation_positives)
    if not method.relation_weighted:
        return relation_loss(logits, positives)
    if d is None:
        raise ValueError("the intervention relation loss (eq. 6) needs the ACDE d, got None")
    return relation_loss(logits, positives, similarity_weights(d, beta))


def dist_term(grid: ACDEGrid, batch: Batch, method: MethodSpec) -> Tensor:
    """The dist loss (Sec. 3.4): the ACDE (eq. 5) between contexts that should be equal,
    minimised; the pairs are ``method.dist_pairs``: the same-trajectory ones, or the
    same-environment ones for the oracle ``true_label``.

    Only those pairs are computed, with gradient (:meth:`ria_core.method.intervention.ACDEGrid.at`).
    """
    if method.dist_pairs is None:
        raise ValueError(f"method {method.name!r} has no dist loss (dist='none')")
    same = batch.same(method.dist_pairs)
    off_diagonal = ~torch.eye(len(same), dtype=torch.bool, device=same.device)
    rows, cols = torch.nonzero(same & off_diagonal, as_tuple=True)
    d_pairs = grid.at(rows, cols)  # [P]
    d = torch.zeros(same.shape, dtype=d_pairs.dtype, device=d_pairs.device)
    return dist_loss(d.index_put((rows, cols), d_pairs), same)


def backward_term(model: DynamicsModel, rows: FutureRows) -> Tensor:
    """CaDM's backward loss: the Gaussian NLL of the backward model b(s', a, z), which predicts
    the normalised ``s - s'`` (the negated target of f) of every future transition."""
    mean, log_var = model.backward(rows.next_obs, rows.act, rows.z)
    return gaussian_nll(mean, log_var, -rows.target.unsqueeze(0).expand_as(mean))


# ---------------------------------------------------------------------- the sum
def loss_weights(config: Config) -> dict[str, float]:
    """The weight of each term in the total: knobs of the config, whichever terms the method
    uses (:class:`~ria_core.method.methods.MethodSpec` says which)."""
    return {
        "nll": 1.0,
        "reg": 1.0,
        "relation": config.relation_weight,
        "dist": config.dist_weight,
        "backward": config.backward_weight,
    }


def compute_losses(
    model: DynamicsModel,
    batch: Batch,
    method: MethodSpec,
    config: Config,
    generator: torch.Generator | None = None,
    iteration: int | None = None,
) -> dict[str, Tensor]:
    """All loss terms of one batch, and their weighted sum under ``"total"``.

    ``generator`` draws the ACDE's state and member subsets (``config.acde_states``,
    ``config.acde_members``). ``iteration``: the iteration of Algorithm 1 the step belongs to
    (None: past every schedule, as for a trained model); TMCL's heads all learn from every
    segment in its first ``config.tmcl_warmup_iterations`` iterations, the winners only after.
    """
    warmup = iteration is not None and iteration < config.tmcl_warmup_iterations
    z = model.encode(batch.history, batch.params)  # [B, dz] or None
    rows = future_rows(model, batch, z)
    terms: dict[str, Tensor] = {
        "nll": prediction_term(model, rows, method, warmup),
        "reg": regularization_term(model),
    }
    grid = None
    if method.relation_weighted or method.dist_pairs is not None:
        # The intervention's states: the B*M future transitions (or a random subset of them),
        # each under every context. Only the dist loss needs the gradient.
        with torch.set_grad_enabled(torch.is_grad_enabled() and method.dist_pairs is not None):
            grid = acde_grid(
                model,
                rows.obs,
                rows.act,
                z,
                states=config.acde_states,
                members=config.acde_members,
                generator=generator,
            )
    d = None
    if method.relation_weighted:
        d = intervention_distances(model, grid, rows, z, method)
    if method.relation_positives is not None:
        terms["relation"] = relation_term(model, z, batch, method, d, config.beta)
    if method.dist_pairs is not None:
        terms["dist"] = dist_term(grid, batch, method)
    if model.backward_model is not None:
        terms["backward"] = backward_term(model, rows)

    weights = loss_weights(config)
    terms["total"] = sum(weights[k] * v for k, v in terms.items())
    if d is not None:
        off = ~torch.eye(len(d), dtype=torch.bool, device=d.device)
        terms["acde_all"] = d[off].mean()  # diagnostic only: not in the total
    return terms
