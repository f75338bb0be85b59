"""TMCL (Seo et al. 2020, "Trajectory-wise Multiple Choice Learning"): its model, losses and
head choice.

The model, :class:`TMCLDynamics`, is the library's model wrapper with a
:class:`~ria_core.method.networks.multihead.MultiHeadGaussianEnsemble` as f (H heads on a shared
trunk, z at the heads). Training is multiple-choice learning over trajectory segments: a batch
holds a few samples from each of several trajectories (a *segment* is the samples of one
trajectory in the batch); each segment goes to the head that predicts it best, and only that
head learns from it, so the heads specialise to groups of environments. During a warm-up (TMCL:
the first 3 iterations) every head learns from every segment, so that all heads start from
useful dynamics before they compete.

At test time TMCL *adapts*: at every real step it picks, per episode, the head with the lowest
prediction error on the episode's last few (at most 9) real transitions (:func:`choose_head`).
Without adaptation (the paper's ``tmcl_no_adapt``) no head is picked: the model predicts with the
mean over heads (:func:`no_adaptation_heads`). The chosen heads reach the planner beside z, in a
:class:`HeadContext`.

Shapes use E = ensemble size, H = heads, N = rows, S = segments, n = environments (episodes),
m = recent transitions per episode.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.networks import ProbabilisticEnsemble
from ria_core.method.networks.multihead import MEAN_HEAD, MultiHeadGaussianEnsemble
from ria_core.planning.scoring import Context

__all__ = [
    "MAX_ADAPT_TRANSITIONS",
    "MEAN_HEAD",
    "HeadContext",
    "HeadPredictor",
    "TMCLDynamics",
    "assign_heads",
    "choose_head",
    "head_errors",
    "no_adaptation_heads",
    "recent_transitions",
    "row_head_losses",
    "segment_head_losses",
    "select_heads",
    "tmcl_loss",
]


@dataclass(frozen=True)
class HeadContext:
    """What TMCL holds fixed over the planning horizon: z and the head it chose from the
    episode's recent transitions (a :class:`~ria_core.planning.HeldContext`).

    Every field is a tensor whose leading dims are the rows (``[n, ...]`` per environment from
    :meth:`TMCLDynamics.planning_context`; ``[E, M, ...]`` once the planner has laid it out per
    model row).
    """

    z: Tensor | None
    """``[n, dz]`` the context z, or None for a context-free model."""
    head: Tensor
    """``[n]`` long: the chosen prediction head of each row (-1: the mean over heads)."""

    def map(self, fn: Callable[[Tensor], Tensor]) -> HeadContext:
        """The same context with ``fn`` applied to each field (to lay out or slice its rows)."""
        return HeadContext(None if self.z is None else fn(self.z), fn(self.head))


MAX_ADAPT_TRANSITIONS = 9
"""TMCL adapts on at most the last 9 real transitions of the current episode."""

HeadPredictor = Callable[[Tensor, Tensor, Tensor, Tensor | None], tuple[Tensor, Tensor]]
"""``predict_all(obs [R, ds], act [R, da], next_obs [R, ds], z [R, dz] | None)`` ->
``(mean_all [E, H, R, ds], target [R, ds])``: every member's and head's predicted mean and the
true target, both in the space the error is measured in (the model's normalised state-difference
space). :meth:`TMCLDynamics.head_predictor` is one."""


# ---------------------------------------------------------------------- training
def _check_heads(mean_all: Tensor, log_var_all: Tensor, target: Tensor) -> Tensor:
    """Validate shapes; return the target as ``[E or 1, 1, N, d]`` (broadcasts over heads)."""
    if mean_all.dim() != 4 or mean_all.shape != log_var_all.shape:
        raise ValueError(
            "mean_all and log_var_all must both have shape [E, H, N, d], got "
            f"{tuple(mean_all.shape)} and {tuple(log_var_all.shape)}"
        )
    n_members, _, n_rows, d = mean_all.shape
    if target.shape == (n_rows, d):
        return target.view(1, 1, n_rows, d)
    if target.shape == (n_members, n_rows, d):
        return target.unsqueeze(1)
    raise ValueError(
        f"target must have shape [N={n_rows}, {d}] or [E={n_members}, N, {d}], "
        f"got {tuple(target.shape)}"
    )


def row_head_losses(mean_all: Tensor, log_var_all: Tensor, target: Tensor) -> Tensor:
    """The PETS objective of every (head, row), averaged over members and output dims.

    The same per-element form as :func:`ria_core.method.losses.gaussian_nll`:
    ``(mean - target)^2 exp(-log_var) + log_var``; ``row_head_losses(...)[h].mean()`` equals
    ``gaussian_nll(mean_all[:, h], log_var_all[:, h], target)``.

    Args:
        mean_all: ``[E, H, N, d]``.
        log_var_all: ``[E, H, N, d]``.
        target: ``[N, d]`` or ``[E, N, d]``.

    Returns:
        ``[H, N]``.
    """
    target = _check_heads(mean_all, log_var_all, target)
    per_element = (mean_all - target).square() * torch.exp(-log_var_all) + log_var_all
    return per_element.mean(dim=(0, 3))


def _segments(segment_ids: Tensor, n_rows: int) -> tuple[Tensor, Tensor]:
    """``segment_ids [N]`` (any integers) -> ``(inverse [N] in 0..S-1, counts [S])``."""
    if segment_ids.shape != (n_rows,) or segment_ids.dtype.is_floating_point:
        raise ValueError(
            f"segment_ids must be an integer tensor [N={n_rows}], got "
            f"{tuple(segment_ids.shape)} {segment_ids.dtype}"
        )
    _, inverse, counts = torch.unique(segment_ids, return_inverse=True, return_counts=True)
    return inverse, counts


def _segment_means(per_row: Tensor, inverse: Tensor, counts: Tensor) -> Tensor:
    """``per_row [H, N]`` -> ``[H, S]`` mean over each segment's rows."""
    sums = per_row.new_zeros(per_row.shape[0], len(counts)).index_add(1, inverse, per_row)
    return sums / counts.to(per_row.dtype)


def segment_head_losses(
    mean_all: Tensor, log_var_all: Tensor, target: Tensor, segment_ids: Tensor
) -> Tensor:
    """Each head's loss on each segment of the batch.

    Args:
        mean_all: ``[E, H, N, d]`` every head's predicted mean.
        log_var_all: ``[E, H, N, d]``.
        target: ``[N, d]`` or ``[E, N, d]``.
        segment_ids: ``[N]`` integer segment of each row (e.g. ``Batch.traj``: the samples of
            one trajectory in the batch form its segment).

    Returns:
        ``[H, S]``: the PETS objective (:func:`row_head_losses`) averaged over each segment's
        rows. Column k is the k-th smallest id of ``segment_ids`` (``torch.unique`` order).
    """
    per_row = row_head_losses(mean_all, log_var_all, target)  # [H, N]
    inverse, counts = _segments(segment_ids, per_row.shape[1])
    return _segment_means(per_row, inverse, counts)


def assign_heads(head_losses: Tensor) -> Tensor:
    """Multiple-choice assignment: the head with the lowest loss on each segment.

    Args:
        head_losses: ``[H, S]`` (from :func:`segment_head_losses`).

    Returns:
        ``[S]`` long, values in ``0..H-1`` (ties go to the lower index).
    """
    if head_losses.dim() != 2:
        raise ValueError(f"head_losses must have shape [H, S], got {tuple(head_losses.shape)}")
    return head_losses.detach().argmin(dim=0)


def tmcl_loss(
    mean_all: Tensor,
    log_var_all: Tensor,
    target: Tensor,
    segment_ids: Tensor,
    warmup: bool,
) -> tuple[Tensor, Tensor]:
    """TMCL's prediction loss of one batch.

    * ``warmup=True``: every head learns from every row equally, the mean over heads of the
      PETS objective, ``mean_h gaussian_nll(mean_all[:, h], log_var_all[:, h], target)``.
    * ``warmup=False`` (winner-take-all): each row's loss is that of its segment's assigned head
      (:func:`assign_heads`, computed without gradient), averaged over all rows. So a head gets
      gradient only from the segments it wins; with equal-sized segments (as the sampler makes
      them) this is the mean over segments of the winner's segment loss.

    Both forms average over rows, so the loss keeps its scale when warm-up ends.

    Args:
        mean_all: ``[E, H, N, d]``.
        log_var_all: ``[E, H, N, d]``.
        target: ``[N, d]`` or ``[E, N, d]``.
        segment_ids: ``[N]`` integer segment of each row.
        warmup: all heads (True) or winners only (False).

    Returns:
        loss: a scalar.
        assignment: ``[S]`` long, each segment's best head (also reported during warm-up, for
            logging), in ``torch.unique(segment_ids)`` order.
    """
    per_row = row_head_losses(mean_all, log_var_all, target)  # [H, N]
    inverse, counts = _segments(segment_ids, per_row.shape[1])
    assignment = assign_heads(_segment_means(per_row.detach(), inverse, counts))
    if warmup:
        return per_row.mean(), assignment
    winner = assignment[inverse]  # [N]
    return per_row.gather(0, winner.unsqueeze(0)).mean(), assignment


# ---------------------------------------------------------------------- test-time head choice
def recent_transitions(
    history: Tensor,
    obs_dim: int,
    act_dim: int,
    max_transitions: int = MAX_ADAPT_TRANSITIONS,
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Split the planner's history window into the last ``m`` transitions and their validity.

    Args:
        history: ``[n, k, 2*ds + da]`` raw rows ``[obs, act, next_obs]``, oldest first, zero rows
            before the episode start (as :func:`ria_core.method.rollout.history_window` makes them).
        obs_dim: ds.
        act_dim: da.
        max_transitions: keep at most the last this many rows (``m = min(k, max_transitions)``).

    Returns:
        obs ``[n, m, ds]``, act ``[n, m, da]``, next_obs ``[n, m, ds]``, valid ``[n, m]`` bool:
        False for the all-zero padding rows (the same rule as ``ContextualDynamics.encode``).
    """
    if history.dim() != 3 or history.shape[-1] != 2 * obs_dim + act_dim:
        raise ValueError(
            f"history must have shape [n, k, {2 * obs_dim + act_dim}], got {tuple(history.shape)}"
        )
    if max_transitions < 1:
        raise ValueError(f"max_transitions must be >= 1, got {max_transitions}")
    rows = history[:, -max_transitions:]
    valid = rows.abs().sum(dim=-1) > 0
    obs, act = rows[..., :obs_dim], rows[..., obs_dim : obs_dim + act_dim]
    return obs, act, rows[..., obs_dim + act_dim :], valid


@torch.no_grad()
def head_errors(
    predict_all: HeadPredictor,
    obs: Tensor,
    act: Tensor,
    next_obs: Tensor,
    z: Tensor | None = None,
    valid: Tensor | None = None,
) -> Tensor:
    """Each head's prediction error on each episode's recent transitions.

    The error of head h on episode i is the mean squared error of the predicted MEAN in the
    model's normalised target space, averaged over the ensemble members, the state dims and the
    valid transitions of episode i: ``mean_{e, j valid, s} (mean_all[e, h, (i, j), s] -
    target[(i, j), s])^2``. The squared error of the mean, not the NLL, so that a head with a
    wide predicted variance is not preferred for being unsure.

    Args:
        predict_all: see :data:`HeadPredictor`.
        obs: ``[n, m, ds]`` recent real transitions per episode.
        act: ``[n, m, da]``.
        next_obs: ``[n, m, ds]``.
        z: ``[n, dz]`` the context of each episode (used for all its m rows; the planner's
            current z, so the head is judged with the context it will plan with), or None.
        valid: ``[n, m]`` bool (None: all valid); invalid rows are ignored.

    Returns:
        ``[H, n]``; NaN for an episode without any valid row.
    """
    if obs.dim() != 3 or act.shape[:2] != obs.shape[:2] or next_obs.shape != obs.shape:
        raise ValueError(
            "obs, act, next_obs must be [n, m, ds], [n, m, da], [n, m, ds], got "
            f"{tuple(obs.shape)}, {tuple(act.shape)}, {tuple(next_obs.shape)}"
        )
    n_envs, m = obs.shape[:2]
    if valid is None:
        valid = torch.ones(n_envs, m, dtype=torch.bool, device=obs.device)
    if valid.shape != (n_envs, m):
        raise ValueError(f"valid must have shape [{n_envs}, {m}], got {tuple(valid.shape)}")
    z_rows = None
    if z is not None:
        if z.dim() != 2 or z.shape[0] != n_envs:
            raise ValueError(f"z must have shape [n={n_envs}, dz], got {tuple(z.shape)}")
        z_rows = z.unsqueeze(1).expand(-1, m, -1).reshape(n_envs * m, -1)
    mean_all, target = predict_all(
        obs.reshape(n_envs * m, -1),
        act.reshape(n_envs * m, -1),
        next_obs.reshape(n_envs * m, -1),
        z_rows,
    )
    sq = (mean_all - target).square().mean(dim=(0, 3))  # [H, n*m]
    sq = sq.reshape(-1, n_envs, m)
    weight = valid.to(sq.dtype)
    # 0/0 = NaN marks the episodes with nothing to adapt on.
    return (sq * weight).sum(dim=-1) / weight.sum(dim=-1)


def choose_head(
    predict_all: HeadPredictor,
    obs: Tensor,
    act: Tensor,
    next_obs: Tensor,
    z: Tensor | None = None,
    valid: Tensor | None = None,
) -> Tensor:
    """TMCL's adaptation: per episode, the head with the lowest :func:`head_errors`.

    Arguments as :func:`head_errors`.

    Returns:
        ``[n]`` long: the chosen head, or :data:`MEAN_HEAD` (-1, the no-adaptation rule) for
        an episode with no valid transition yet (its first step).
    """
    errors = head_errors(predict_all, obs, act, next_obs, z, valid)
    no_data = errors.isnan().all(dim=0)
    best = errors.nan_to_num(nan=torch.inf).argmin(dim=0)
    return torch.where(no_data, torch.full_like(best, MEAN_HEAD), best)


def no_adaptation_heads(n: int, device: torch.device | str | None = None) -> Tensor:
    """TMCL without adaptation (``tmcl_no_adapt``): :data:`MEAN_HEAD` for every episode.

    The fixed rule is the mean over heads (the moment-matched mixture of
    :meth:`~ria_core.method.networks.multihead.MultiHeadGaussianEnsemble.forward`, whose mean is the
    heads' average mean), not a fixed head such as head 0: which head specialises on which
    environments is decided by the random initialisation, so "head 0" would be an arbitrary
    specialist and the result would depend on the seed's luck. The average treats the heads
    symmetrically, uses every head's knowledge, and its mean is the prediction with the least
    expected squared error when each head is equally likely to be the right one.

    Returns:
        ``[n]`` long, all -1.
    """
    return torch.full((n,), MEAN_HEAD, dtype=torch.long, device=device)


def select_heads(
    predict_all: HeadPredictor,
    history: Tensor,
    obs_dim: int,
    act_dim: int,
    z: Tensor | None,
    adapt: bool,
    max_transitions: int = MAX_ADAPT_TRANSITIONS,
) -> Tensor:
    """The head of each episode for its next plan: what the planner calls every real step.

    Args:
        predict_all: see :data:`HeadPredictor`.
        history: ``[n, k, 2*ds + da]`` the agent's history window (zero rows before the start).
        obs_dim: ds. act_dim: da.
        z: ``[n, dz]`` the current contexts (or None).
        adapt: ``True`` for ``tmcl`` (:func:`choose_head` on the last ``max_transitions`` valid
            rows, the mean over heads while there are none); ``False`` for ``tmcl_no_adapt``
            (:func:`no_adaptation_heads`).
        max_transitions: the adaptation window, at most 9 in TMCL.

    Returns:
        ``[n]`` long head indices, -1 meaning the mean over heads.
    """
    if not adapt:
        return no_adaptation_heads(history.shape[0], history.device)
    obs, act, next_obs, valid = recent_transitions(history, obs_dim, act_dim, max_transitions)
    return choose_head(predict_all, obs, act, next_obs, z, valid)


# ---------------------------------------------------------------------- the model
class TMCLDynamics(ContextualDynamics):
    """TMCL's model: :class:`~ria_core.method.dynamics.ContextualDynamics` with a multi-head f.

    f is a :class:`~ria_core.method.networks.multihead.MultiHeadGaussianEnsemble`; what differs from
    the single-head model is what the heads change: the prediction loss is multiple-choice
    learning over trajectory segments (:func:`tmcl_loss`), the planner holds the chosen head
    fixed beside z (a :class:`HeadContext`, from :func:`select_heads`),
    and every other prediction (the ACDE's, the mean function's) is the mean over heads.
    """

    def build_dynamics_network(
        self, sizes: dict[str, int], z_injection: str
    ) -> ProbabilisticEnsemble:
        """f: the multi-head ensemble (z enters at the heads, whatever ``z_injection``)."""
        if self.method.n_heads < 2:
            raise ValueError(
                f"TMCLDynamics needs a method with >= 2 heads, got {self.method.name!r} "
                f"with {self.method.n_heads}"
            )
        ds, da = self.obs_dim, self.act_dim
        return MultiHeadGaussianEnsemble(ds + da, ds, n_heads=self.method.n_heads, **sizes)

    def forward(
        self, obs: Tensor, act: Tensor, z: Tensor | None, head: Tensor | int | None = None
    ) -> tuple[Tensor, Tensor]:
        """Every member on the same rows: ``[N, .]`` -> mean, log_var ``[E, N, ds]``; ``head``
        picks the head per row (None: the mean over heads, see
        :meth:`~ria_core.method.networks.multihead.MultiHeadGaussianEnsemble.forward`)."""
        x = self.per_member(self.model_input(obs, act))
        return self.dynamics(x, self._per_member(z), head)

    def forward_all(self, obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """Every head, ``[N, .]`` -> mean, log_var ``[E, H, N, ds]``."""
        x = self.per_member(self.model_input(obs, act))
        return self.dynamics.forward_all(x, self._per_member(z))

    def head_predictor(
        self, obs: Tensor, act: Tensor, next_obs: Tensor, z: Tensor | None
    ) -> tuple[Tensor, Tensor]:
        """A :data:`HeadPredictor`: all heads' means and the normalised target."""
        mean_all, _ = self.forward_all(obs, act, z)
        return mean_all, self.target(obs, next_obs)

    def planning_context(self, history: Tensor, params: Tensor | None = None) -> HeadContext:
        """z and the head of each episode (:func:`select_heads`: the adapted head, or the mean
        over heads without adaptation)."""
        z = self.encode(history, params)
        heads = select_heads(
            self.head_predictor,
            history,
            self.obs_dim,
            self.act_dim,
            z,
            adapt=self.method.adapt_heads,
        )
        return HeadContext(z, heads)

    def pairwise_mean(
        self, obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """The mean over members and heads for every (state i, context j): ``[1, S, B, ds]``.

        No fast path and no member subset: the pairs are tiled through
        :meth:`~ria_core.method.dynamics.ContextualDynamics.mean_fn`."""
        if members is not None:
            raise ValueError("TMCLDynamics.pairwise_mean averages all members; got members")
        n_s, n_b = len(obs), len(z)
        mean = self.mean_fn(
            obs.repeat_interleave(n_b, 0), act.repeat_interleave(n_b, 0), z.repeat(n_s, 1)
        )
        return mean.reshape(1, n_s, n_b, -1)

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Context, sample: bool = False
    ) -> Tensor:
        """PlanningModel: ``obs [E, M, ds], act [E, M, da]`` and the rows of a
        :class:`HeadContext` (z ``[E, M, dz]``, head ``[E, M]``) ->
        ``[E, M, ds]``."""
        if not isinstance(z, HeadContext):
            raise TypeError(
                "TMCLDynamics plans with a HeadContext (from planning_context), got "
                f"{type(z).__name__}"
            )
        # The planner lays out the same rows for every member, so member 0's heads are [M].
        mean, log_var = self.dynamics(self.model_input(obs, act), z.z, z.head[0])
        return self.next_obs_from(obs, mean, log_var, sample)
