"""Scoring candidate action sequences with a dynamics model: the score function MPC plans with.

:class:`ModelScorer` turns a model (:class:`PlanningModel`) and the known reward into the
:class:`~ria_core.planning.mpc.Scorer` of :class:`~ria_core.planning.mpc.MPCAgent`: once per real
step it asks the model what to hold fixed over the horizon (``planning_context``: z, say), and
its score function rolls every candidate out through the ensemble (particles, TS-inf or mean
propagation, float32 or bfloat16) and sums the reward.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import torch
from torch import Tensor

from ria_core.planning.mpc import MPCAgent, PlannerConfig, ScoreFn, resolve_precision

RewardFn = Callable[[Tensor, Tensor, Tensor], Tensor]
"""``reward_fn(obs [..., ds], act [..., da], next_obs [..., ds]) -> rew [...]``."""


@runtime_checkable
class HeldContext(Protocol):
    """What a model holds fixed over the horizon when that is more than z (TMCL's
    :class:`~ria_core.method.tmcl.HeadContext`): rows that the planner can lay out and slice."""

    def map(self, fn: Callable[[Tensor], Tensor]) -> HeldContext:
        """The same context with ``fn`` applied to each of its row tensors."""
        ...


Context = Tensor | HeldContext | None
"""What a model holds fixed over the horizon: z ``[n, dz]``, a :class:`HeldContext`, or None
(no context)."""


def map_context(context: Context, fn: Callable[[Tensor], Tensor]) -> Context:
    """``fn`` applied to the rows of a :data:`Context`, whichever form it has."""
    if context is None:
        return None
    if isinstance(context, Tensor):
        return fn(context)
    return context.map(fn)


@runtime_checkable
class PlanningModel(Protocol):
    """What the planner needs from a dynamics model.

    The model is used as given: put it in eval mode and on its device before planning.
    """

    ensemble_size: int
    """Number of ensemble members E."""

    def planning_context(self, history: Tensor, params: Tensor | None = None) -> Context:
        """What the model holds fixed over the horizon, from the last k real transitions: the
        context z of a contextual model, None for a context-free one, or a :class:`HeldContext`
        for a model that holds more (TMCL: its chosen head).

        Args:
            history: ``[n, k, 2*ds + da]`` rows ``[obs, act, next_obs]``, oldest first, zero rows
                for steps before the episode start.
            params: ``[n, P]`` the settings' true parameters; only the known-parameters control
                reads them (the scorer passes what :meth:`ModelScorer.set_settings` was given).

        Returns:
            ``z [n, dz]``, a :class:`HeldContext` of ``n`` rows, or None.
        """
        ...

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Context, sample: bool = False
    ) -> Tensor:
        """One step of every ensemble member on its own block of rows.

        What ``planning_context`` returned reaches this method laid out per row
        (:func:`map_context`).

        Args:
            obs: ``[E, M, ds]``; row block ``e`` goes through member ``e``.
            act: ``[E, M, da]``.
            z: ``[E, M, dz]``, a :class:`HeldContext` of such rows, or None.
            sample: draw from the predicted Gaussian instead of returning its mean.

        Returns:
            ``[E, M, ds]`` predicted next observations.
        """
        ...


def _model_device(model: object) -> torch.device:
    """The device of a torch module's first parameter, CPU for anything else."""
    if isinstance(model, torch.nn.Module):
        for p in model.parameters():
            return p.device
    return torch.device("cpu")


class ModelScorer:
    """The model's predicted return of candidate action sequences (a
    :class:`~ria_core.planning.mpc.Scorer`).

    Args:
        model: the dynamics model (see :class:`PlanningModel`), in eval mode, on its device.
        reward_fn: known reward, batched over leading dims (e.g. ``FamilySpec.reward_fn``).
        cfg: planner knobs (the scorer reads ``particles``, ``propagation``, ``sample``,
            ``precision`` and ``max_rows``).
        device: where scoring runs (None: the model's parameters' device, else CPU).
    """

    def __init__(
        self,
        model: PlanningModel,
        reward_fn: RewardFn,
        cfg: PlannerConfig | None = None,
        device: str | torch.device | None = None,
    ) -> None:
        self.model = model
        self.reward_fn = reward_fn
        self.cfg = cfg = cfg if cfg is not None else PlannerConfig()
        self.device = torch.device(device) if device is not None else _model_device(model)
        n_members = int(model.ensemble_size)
        if cfg.propagation == "ts_inf" and cfg.particles % n_members != 0:
            raise ValueError(
                f"PlannerConfig.particles={cfg.particles} must be a multiple of the model's "
                f"ensemble_size={n_members} for propagation='ts_inf'"
            )
        self.n_members = n_members
        self.precision = resolve_precision(cfg.precision, self.device)
        """The precision planning really uses (``cfg.precision`` with ``"auto"`` resolved)."""
        self.max_rows = cfg.max_rows
        """Rows per member per model pass (``cfg.max_rows`` with ``"auto"`` resolved)."""
        if cfg.max_rows == "auto":
            cpu32 = self.device.type == "cpu" and self.precision == "float32"
            self.max_rows = 1024 if cpu32 else None
        self.settings: Tensor | None = None
        """``[n, P]`` the true parameters of the episodes being planned (None: not told)."""
        # Only the known-parameters control reads them; other planning models (the true-physics
        # oracle, the book's stand-ins) keep the one-argument planning_context.
        method = getattr(model, "method", None)
        self.reads_settings = bool(getattr(method, "knows_parameters", False))

    def set_settings(self, params: np.ndarray | None) -> None:
        """Tell the scorer the true parameters ``[n, P]`` of the ``n`` episodes it plans
        (``collect`` does, at each reset); only a known-parameters model reads them."""
        self.settings = (
            None
            if params is None
            else torch.as_tensor(params, dtype=torch.float32, device=self.device)
        )

    def __call__(self, obs: Tensor, history: Tensor) -> ScoreFn:
        """The score function of one real step: what the model holds fixed is computed once
        here, from the real history, and held over every candidate and CEM iteration."""
        if self.reads_settings:
            context = self.model.planning_context(history, self.settings)
        else:
            context = self.model.planning_context(history)
        return lambda cand: self.returns(obs, context, cand)

    def returns(self, obs: Tensor, z: Context, cand: Tensor) -> Tensor:
        """Mean model return of each candidate.

        Args:
            obs: ``[n, ds]`` start observations.
            z: ``[n, dz]``, a :class:`HeldContext` of ``n`` rows, or None.
            cand: ``[n, P, H, da]`` candidate action sequences.

        Returns:
            ``[n, P]`` return summed over the horizon, averaged over particles.
        """
        cfg = self.cfg
        n, pop, horizon, da = cand.shape
        n_members = self.n_members
        # Rows are laid out [E, n, P, r] so that member e's block is contiguous: "ts_inf" binds
        # particle (e, r) to member e; "mean" has E copies of every particle, averaged each step.
        if not cfg.sample:
            # Deterministic predictions: the particles of one member (ts_inf), or all particles
            # (mean), coincide, so one copy gives the same mean return, particles/E times cheaper.
            per_member = 1
        elif cfg.propagation == "ts_inf":
            per_member = cfg.particles // n_members
        else:
            per_member = cfg.particles
        rows = n * pop * per_member
        if self.max_rows is not None and n > 1 and rows > self.max_rows:
            step = max(1, self.max_rows // (pop * per_member))
            return torch.cat(
                [
                    self.returns(
                        obs[i : i + step],
                        map_context(z, lambda t, i=i: t[i : i + step]),
                        cand[i : i + step],
                    )
                    for i in range(0, n, step)
                ]
            )
        lead = (n_members, n, pop, per_member)

        def per_env(x: Tensor) -> Tensor:  # [n, ...] -> [E, rows, ...]
            tail = x.shape[1:]
            return x[None, :, None, None].expand(*lead, *tail).reshape(n_members, rows, *tail)

        def per_cand(x: Tensor) -> Tensor:  # [n, P, f] -> [E, rows, f]
            return x[None, :, :, None].expand(*lead, x.shape[-1]).reshape(n_members, rows, -1)

        state = per_env(obs)
        z_rows = map_context(z, per_env)
        total = torch.zeros(lead, dtype=obs.dtype, device=obs.device)
        for h in range(horizon):
            act = per_cand(cand[:, :, h])
            with torch.autocast(
                self.device.type, dtype=torch.bfloat16, enabled=self.precision == "bfloat16"
            ):
                next_state = self.model.predict_next_obs(state, act, z_rows, sample=cfg.sample)
            next_state = next_state.to(state.dtype)  # accumulate states in float32
            if cfg.propagation == "mean":
                next_state = next_state.mean(dim=0, keepdim=True).expand_as(next_state)
            total += self.reward_fn(state, act, next_state).reshape(lead)
            state = next_state
        if cfg.propagation == "mean":
            total = total[:1]  # the E copies are identical
        return total.mean(dim=(0, 3))


def model_agent(
    model: PlanningModel,
    reward_fn: RewardFn,
    action_low: np.ndarray,
    action_high: np.ndarray,
    cfg: PlannerConfig | None = None,
    seed: int | None = None,
    device: str | torch.device | None = None,
) -> MPCAgent:
    """An MPC agent that plans with ``model``'s predicted returns: ``MPCAgent(ModelScorer(model,
    reward_fn, cfg, device), action_low, action_high, cfg, seed)``."""
    return MPCAgent(ModelScorer(model, reward_fn, cfg, device), action_low, action_high, cfg, seed)
