"""The base rate of the relation loss: what a head that ignores the contexts would score.

The relation loss (eq. 2 or eq. 6) is a binary cross-entropy over the ordered pairs i != j of a
batch, with target ``t = y`` (eq. 2: y = 1 for pairs of one trajectory, or of one setting for
the oracle) or ``t = y + (1 - y) w`` (eq. 6, w the ACDE similarity). A head that gives every
pair the same probability c scores, on average, ``-[t_bar log c + (1 - t_bar) log(1 - c)]``,
least at ``c = t_bar``, the mean target: the *base-rate loss*

    ``H(t_bar) = -t_bar log t_bar - (1 - t_bar) log(1 - t_bar)``  (nats),

the binary entropy of the mean target. A relation loss at ``H(t_bar)`` says the head is no
better than that constant; ``log 2`` is the base rate only when half the targets are 1. The
least loss any head can reach is the mean entropy of the targets themselves, 0 for the hard
labels of eq. 2 and above 0 for the soft ones of eq. 6.

The mean target depends on how batches are drawn: :class:`ria_core.method.data.SegmentSampler` takes
``segments_per_trajectory`` samples from each of ``batch_size / segments_per_trajectory``
trajectories, drawn *with* replacement when the data hold fewer trajectories than that (the
first iterations of a short run), so the same trajectory can fill several slots of a batch and
the share of positive pairs is higher. :func:`relation_base_rates` measures it per iteration of
a run, on batches drawn the same way from the trajectories the run had at that iteration.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import torch
from torch import Tensor

from ria_core.method.config import Config
from ria_core.method.data import Batch, SegmentSampler, TransitionDataset
from ria_core.method.dynamics import DynamicsModel
from ria_core.method.intervention import acde_grid, similarity_weights
from ria_core.method.methods import MethodSpec, get_method
from ria_core.method.objective import future_rows, intervention_distances


def binary_entropy(p: float | np.ndarray) -> float | np.ndarray:
    """``H(p) = -p log p - (1 - p) log(1 - p)`` in nats (0 at p = 0 and p = 1)."""
    q = np.clip(np.asarray(p, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -np.where(q > 0, q * np.log(q), 0.0) - np.where(q < 1, (1 - q) * np.log1p(-q), 0.0)
    return float(h) if np.ndim(h) == 0 else h


def relation_targets(
    model: DynamicsModel,
    batch: Batch,
    method: MethodSpec,
    config: Config,
    generator: torch.Generator | None = None,
) -> Tensor:
    """The target ``[B, B]`` of every pair of ``batch`` in ``method``'s relation loss, as
    :func:`ria_core.method.objective.relation_term` builds it: ``y`` for eq. 2 (same trajectory, or
    same setting for ``true_label``), ``y + (1 - y) w`` for eq. 6 with the ACDE weights of
    ``model`` (the states and members drawn with ``generator``, as in training)."""
    if method.relation_positives is None:
        raise ValueError(f"method {method.name!r} has no relation loss")
    if not method.relation_weighted:
        return batch.same(method.relation_positives).float()
    with torch.no_grad():
        z = model.encode(batch.history, batch.params)
        rows = future_rows(model, batch, z)
        grid = acde_grid(
            model,
            rows.obs,
            rows.act,
            z,
            states=config.acde_states,
            members=config.acde_members,
            generator=generator,
        )
        w = similarity_weights(intervention_distances(model, grid, rows, z, method), config.beta)
    y = batch.same_trajectory().float()
    return y + (1 - y) * w


def relation_base_rates(
    result: Any, n_batches: int = 200, n_model_batches: int = 20, seed: int = 0
) -> pd.DataFrame:
    """Per iteration of a run with a relation loss: the mean target of the pairs i != j of its
    batches and the base-rate loss (module docstring).

    Each iteration's batches are drawn by a :class:`~ria_core.method.data.SegmentSampler` of the
    run's batch shape from the trajectories the run had then (the first ``(i + 1) *
    episodes_per_iteration``, in the order collected). For eq. 6 the weights w come from the
    run's *final* model (the models of earlier iterations are not kept), so that iteration's
    figures are exact for the last iteration only.

    Args:
        result: a trained run, a :class:`ria_core.experiment.run_folder.TrainResult` (from
            :func:`ria_core.experiment.training.train` or ``cached_run``).
        n_batches: batches drawn per iteration where the targets are labels (eq. 2): cheap,
            no model is run.
        n_model_batches: batches drawn per iteration where the targets need the model (eq. 6's
            w, one ACDE per batch).
        seed: seed of the batches (and of eq. 6's state and member draws).

    Returns:
        Indexed by ``iteration``: ``trajectories`` (in the data then), ``mean target``,
        ``base-rate loss`` (``H(mean target)``, nats) and ``least loss`` (the mean entropy of
        the targets: 0 for eq. 2).
    """
    config = result.config
    method = get_method(config.method)
    if method.relation_positives is None:
        raise ValueError(f"method {method.name!r} has no relation loss")
    model = result.model
    model.eval()
    trajectories = result.dataset.trajectories
    rng = np.random.default_rng(seed)
    device = next(model.parameters()).device
    generator = torch.Generator(device=device).manual_seed(seed)
    off = ~torch.eye(config.batch_size, dtype=torch.bool, device=device)
    per_iteration = n_model_batches if method.relation_weighted else n_batches
    rows = []
    for it in range(config.iterations):
        n_traj = min(len(trajectories), (it + 1) * config.episodes_per_iteration)
        data = TransitionDataset(history_len=result.dataset.history_len)
        data.add(trajectories[:n_traj])
        sampler = SegmentSampler(
            data, config.batch_size, config.segments_per_trajectory, rng, config.future_length
        )
        means, floors = [], []
        for _ in range(per_iteration):
            batch = data.batch(
                sampler.sample_index(), device=device, future_length=config.future_length
            )
            t = relation_targets(model, batch, method, config, generator)[off].cpu().numpy()
            means.append(t.mean())
            floors.append(binary_entropy(t).mean())
        mean_target = float(np.mean(means))
        rows.append(
            {
                "iteration": it,
                "trajectories": n_traj,
                "mean target": mean_target,
                "base-rate loss": binary_entropy(mean_target),
                "least loss": float(np.mean(floors)),
            }
        )
    return pd.DataFrame(rows).set_index("iteration")
