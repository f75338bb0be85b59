"""The small experiments of chapters 1, 2 and 4, so that the chapters only call them.

For readers of the book: each function here is one step a chapter runs and explains.

Chapter 1 (dynamics families), on gymnasium environments of :mod:`ria_core.envs`:

* :func:`replay_actions` replays actions from a seeded reset in a pinned setting;
* :func:`angle_from_bottom`, :func:`sign_changes`: the pendulum's swing, read from its
  observations;
* :func:`torque_gain` (measured from one step) and :func:`free_swing_frequency` (from the
  equation of motion): the two coefficients the pendulum's dynamics feel;
* :func:`observe_after`: the observation after one step that moves a single joint.

Chapter 2 (the causal graph), on :class:`~ria_core.teaching.causal.TransitionSCM`:

* :func:`cde_estimates`: eq. 3 and eq. 4 at one point, by three estimators, with standard errors;
* :func:`format_cde_estimates`: the same as printable lines.

Chapter 4 (the relation loss), on fixed contexts, no trained model needed:

* :func:`clustered_contexts`: balanced clusters of contexts that overlap a little;
* :func:`fit_head_and_measure`: fit a relational head to eq. 2 and measure what it leaves for
  the encoder (loss, base-rate loss, pair AUROC, gradient norm);
* :func:`live_head_summary` and :func:`head_notes`: the heads of trained models, and the
  sentences that read them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import gymnasium as gym
    import pandas as pd
    import torch

    from ria_core.teaching.causal import TransitionSCM

PENDULUM_DT = 0.05
"""Seconds per step of the pendulum (gymnasium's ``Pendulum-v1``)."""


# --- chapter 1 -----------------------------------------------------------------------------


def replay_actions(
    env: gym.Env, actions: np.ndarray, seed: int, params: dict[str, float]
) -> np.ndarray:
    """Observations ``[T + 1, ds]`` of ``actions [T, da]`` from a seeded reset in ``params``.

    The same seed gives the same start state, so two rollouts with the same actions differ only
    through the physics in ``params``.
    """
    obs, _ = env.reset(seed=seed, options={"params": params})
    return np.array([obs] + [env.step(act)[0] for act in actions])


def angle_from_bottom(obs: np.ndarray) -> np.ndarray:
    """Pendulum angle ``[T]`` from the hanging position, continuous over time.

    Args:
        obs: ``[T, 3]`` pendulum observations ``[cos theta, sin theta, theta_dot]``.
    """
    # theta - pi has sine -sin(theta) and cosine -cos(theta); unwrap removes the 2 pi jumps.
    return np.unwrap(np.arctan2(-obs[:, 1], -obs[:, 0]))


def sign_changes(angle: np.ndarray) -> np.ndarray:
    """Indices ``i`` where ``angle[i + 1]`` has another sign than ``angle[i]``: two per period of
    a swing about the bottom."""
    return np.flatnonzero(np.sign(angle[1:]) != np.sign(angle[:-1]))


def torque_gain(
    env: gym.Env, params: dict[str, float], seed: int = 0, dt: float = PENDULUM_DT
) -> float:
    """The pendulum's torque gain ``b`` (rad/s^2 per unit of torque), measured, not computed.

    One step with ``u = 1`` minus one step with ``u = 0``, from the same state, changes
    ``theta_dot`` by ``b * dt``; for gymnasium's rod ``b = 3 / (m l^2)``.
    """
    one = replay_actions(env, np.ones((1, 1), np.float32), seed, params)
    zero = replay_actions(env, np.zeros((1, 1), np.float32), seed, params)
    return float((one[1, 2] - zero[1, 2]) / dt)


def free_swing_frequency(params: dict[str, float], g: float = 10.0) -> float:
    """Small-angle free-swing angular frequency ``sqrt(3 g / (2 l))`` (rad/s) of the rod."""
    return float(np.sqrt(3 * g / (2 * params["length"])))


def observe_after(
    env: gym.Env, params: dict[str, float], joint: int | None, seed: int = 3
) -> np.ndarray:
    """The observation after one step that moves only ``joint`` with full action (``None``: no
    joint), from a seeded reset in ``params``."""
    act = np.zeros(env.action_space.shape, np.float32)
    if joint is not None:
        act[joint] = 1.0
    return replay_actions(env, act[None], seed, params)[1]


# --- chapter 2 -----------------------------------------------------------------------------


def cde_estimates(
    scm: TransitionSCM,
    s: float,
    a: float,
    z_i: float,
    z_j: float,
    n_do: int,
    n_obs: int,
    rng: np.random.Generator,
) -> dict[str, tuple[float, float]]:
    """Eq. 3 and eq. 4 for ``scm`` at ``(s, a)``, switching ``Z`` from ``z_j`` to ``z_i``.

    Returns:
        ``{estimator: (value, standard error)}`` for ``"exact"`` (eq. 3 in closed form, error
        0), ``"do"`` (eq. 3 by sampling ``n_do`` per intervened world), ``"ols"`` and ``"knn"``
        (eq. 4 by regression and by nearest neighbours, on ``n_obs`` observational samples).
    """
    from ria_core.teaching.causal import (
        cde_by_conditioning,
        cde_by_intervention,
        cde_closed_form,
    )

    do = cde_by_intervention(scm, s, a, z_i, z_j, n_do, rng, return_se=True)
    data = scm.sample(n_obs, rng)
    ols = cde_by_conditioning(scm, s, a, z_i, z_j, data=data, return_se=True)
    knn = cde_by_conditioning(scm, s, a, z_i, z_j, data=data, method="knn", return_se=True)
    exact = float(cde_closed_form(scm, s, a, z_i, z_j))
    return {"exact": (exact, 0.0), "do": do, "ols": ols, "knn": knn}


_CDE_LABELS = {
    "exact": "closed form, eq. 3",
    "do": "by intervention",
    "ols": "by conditioning (OLS)",
    "knn": "by conditioning (kNN)",
}


def format_cde_estimates(estimates: dict[str, tuple[float, float]]) -> str:
    """The estimates of :func:`cde_estimates` as aligned lines, ``value +- standard error``."""
    lines = []
    for key, (value, se) in estimates.items():
        error = "" if key == "exact" else f" +- {se:.3f}"
        lines.append(f"  {_CDE_LABELS[key]:21s} {value:+.3f}{error}")
    return "\n".join(lines)


# --- chapter 4 -----------------------------------------------------------------------------


def clustered_contexts(
    n_clusters: int = 4, per_cluster: int = 8, dim: int = 10, spread: float = 1.0, seed: int = 0
) -> tuple[torch.Tensor, torch.Tensor]:
    """Fixed contexts in balanced clusters that overlap a little, and their "same" matrix.

    Returns:
        ``z [n, dim]`` (cluster centre plus ``spread`` times standard normal noise) and
        ``same [n, n]`` bool, True for two contexts of one cluster (the diagonal included).
    """
    import torch

    gen = torch.Generator().manual_seed(seed)
    centres = torch.randn(n_clusters, dim, generator=gen)
    cluster = torch.arange(n_clusters).repeat_interleave(per_cluster)
    z = centres[cluster] + spread * torch.randn(len(cluster), dim, generator=gen)
    return z, cluster[:, None] == cluster[None, :]


def base_rate_loss(same: torch.Tensor) -> float:
    """The least relation loss (eq. 2) of a constant head: the entropy ``H(p)`` of the share
    ``p`` of positive pairs ``i != j``, when every row has as many positives as every other."""
    n = len(same)
    p = float((same.sum() - n) / (n * (n - 1)))
    return -(p * math.log(p) + (1 - p) * math.log(1 - p))


def fit_head_and_measure(
    kind: str, z: torch.Tensor, same: torch.Tensor, steps: int = 1500, lr: float = 0.02
) -> dict[str, float]:
    """Fit a fresh relational head of ``kind`` to eq. 2 on fixed contexts, then measure it.

    Only the head's parameters are trained (Adam, full batch, seed 0); the contexts stay
    fixed. This is the measurement of ``tests/test_head_gradient.py``.

    Returns:
        ``{"loss", "base-rate loss", "pair AUROC", "gradient norm to z"}``: the loss at the
        end, the loss of the best constant head, the head's pair AUROC (0.5 is chance) and the
        norm of the loss's gradient with respect to the contexts (what the encoder would get).
    """
    import torch

    from ria_core.analysis.probes import pair_auroc
    from ria_core.method.losses import relation_loss
    from ria_core.method.networks.heads import make_relational_head

    torch.manual_seed(0)
    head = make_relational_head(kind, z.shape[1])
    opt = torch.optim.Adam(head.parameters(), lr=lr)
    for _ in range(steps):
        opt.zero_grad()
        relation_loss(head(z), same).backward()
        opt.step()
    z = z.clone().requires_grad_(True)
    loss = relation_loss(head(z), same)
    (grad_z,) = torch.autograd.grad(loss, z)
    return {
        "loss": loss.item(),
        "base-rate loss": base_rate_loss(same),
        "pair AUROC": pair_auroc(head(z).detach().numpy(), same.numpy()),
        "gradient norm to z": grad_z.norm().item(),
    }


def live_head_summary(result: Any, config: Any, episodes_per_setting: int = 2) -> dict[str, Any]:
    """What a trained model's relational head says about contexts of fresh train episodes.

    Args:
        result: a :class:`~ria_core.experiment.run_folder.TrainResult` (e.g. from
            ``cached_run``).
        config: its :class:`~ria_core.method.config.Config` (for the batch's prior ratio).

    Returns:
        The head's kind, the gradient steps it was trained for, the mean logit over the three
        kinds of pairs of :func:`~ria_core.analysis.probes.pair_masks`, its pair AUROC for
        same-setting pairs (pairs of one trajectory included), the MI estimate read off its
        logits (``log r`` plus the mean logit over same-trajectory pairs, with the batch's prior
        ratio ``r = (B - n_seg) / (n_seg - 1)``), the same formula over pairs of different
        settings (a control: it shares nothing), and ``"balanced"``: whether every context has
        as many partners of each kind as every other.
    """
    import torch

    from ria_core.analysis import collect_contexts
    from ria_core.analysis.probes import pair_auroc, pair_masks
    from ria_core.teaching.mi import mi_from_logits

    ctx = collect_contexts(result, "train", episodes_per_setting=episodes_per_setting, seed=1)
    with torch.no_grad():
        logits = result.model.head.pairwise_logits(torch.as_tensor(ctx.Z)).numpy()
    same_traj, same_env, different = pair_masks(ctx.traj_ids, ctx.labels).values()
    n_seg, batch = config.segments_per_trajectory, config.batch_size
    prior_ratio = (batch - n_seg) / (n_seg - 1)
    masks = (same_traj, same_env, different)
    return {
        "head": type(result.model.head).__name__.removesuffix("RelationalHead").lower(),
        "gradient steps": int(sum(epoch["steps"] for epoch in result.losses)),
        "mean logit, same trajectory": float(logits[same_traj].mean()),
        "mean logit, same env, other trajectory": float(logits[same_env].mean()),
        "mean logit, different env": float(logits[different].mean()),
        "pair AUROC, same env": pair_auroc(logits, ~different),
        "MI estimate (nats)": mi_from_logits(logits[same_traj], prior_ratio),
        "control: different env": mi_from_logits(logits[different], prior_ratio),
        "balanced": all(len(set(mask.sum(1))) == 1 for mask in masks),
    }


LOGIT_COLUMNS = (
    "mean logit, same trajectory",
    "mean logit, same env, other trajectory",
    "mean logit, different env",
)
"""The columns of :func:`live_head_summary` that hold a mean logit per kind of pair."""


def head_notes(table: pd.DataFrame, flat: float = 1e-3) -> str:
    """One Markdown bullet per row of a table of :func:`live_head_summary` rows (index: the
    method), saying what its logits and its MI estimate show.

    A head whose three mean logits lie within ``flat`` of each other gets the sentence that its
    MI estimate is its offset, not information.
    """
    notes = []
    for method, row in table.iterrows():
        logits = row[list(LOGIT_COLUMNS)].to_numpy(dtype=float)
        estimate, control = row["MI estimate (nats)"], row["control: different env"]
        auroc = row["pair AUROC, same env"]
        if np.ptp(logits) < flat:
            notes.append(
                f"- `{method}` ({row['head']} head): the three kinds of pairs get the same mean "
                f"logit, {logits[0]:.3f}; the pair AUROC is {auroc:.2f}. The MI estimate, "
                f"{estimate:.2f} nats, equals the control ({control:.2f}). It is the head's "
                "offset, not information."
            )
        else:
            side = "above" if estimate > control else "not above"
            notes.append(
                f"- `{method}` ({row['head']} head): the mean logits differ by kind of pair "
                f"({', '.join(f'{x:.2f}' for x in logits)}); the pair AUROC is {auroc:.2f}; "
                f"the MI estimate, {estimate:.2f} nats, is {side} the control ({control:.2f})."
            )
    return "\n".join(notes)
