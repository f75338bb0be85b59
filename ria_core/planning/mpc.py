"""Model-predictive control with CEM over a (possibly context-conditioned) ensemble model.

At every real step the agent infers ``z`` once from the real history, then optimises an action
sequence of ``horizon`` steps for every environment at once with :class:`CEMOptimizer`, executes
the first action and keeps the rest (shifted) as the next step's warm start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
import torch
from torch import Tensor

from ria_core.planning.cem import CEMConfig, CEMOptimizer

RewardFn = Callable[[Tensor, Tensor, Tensor], Tensor]
"""``reward_fn(obs [..., ds], act [..., da], next_obs [..., ds]) -> rew [...]``."""


@dataclass(frozen=True)
class PlanningContext:
    """What a model holds fixed over the planning horizon besides z, for models that hold more
    (TMCL: the head it chose from the episode's recent transitions).

    Every field is a tensor whose leading dims are the rows (``[n, ...]`` per environment from
    ``planning_context``; ``[E, M, ...]`` once the planner has laid it out per model row).
    """

    z: Tensor | None
    """``[n, dz]`` the context z, or None for a context-free model."""
    head: Tensor
    """``[n]`` long: the chosen prediction head of each row (-1: the mean over heads)."""

    def map(self, fn: Callable[[Tensor], Tensor]) -> PlanningContext:
        """The same context with ``fn`` applied to each field (to lay out or slice its rows)."""
        return PlanningContext(None if self.z is None else fn(self.z), fn(self.head))


Context = Tensor | PlanningContext | None
"""What a model holds fixed over the horizon: z ``[n, dz]`` (the ``encode`` output), a
:class:`PlanningContext`, or None (no context)."""


def map_context(context: Context, fn: Callable[[Tensor], Tensor]) -> Context:
    """``fn`` applied to the rows of a :data:`Context`, whichever form it has."""
    if context is None:
        return None
    if isinstance(context, PlanningContext):
        return context.map(fn)
    return fn(context)


@runtime_checkable
class PlanningModel(Protocol):
    """What the planner needs from a dynamics model.

    The model is used as given: put it in eval mode and on its device before planning.
    """

    ensemble_size: int
    """Number of ensemble members E."""

    def encode(self, history: Tensor) -> Tensor | None:
        """Context from the last k real transitions.

        Args:
            history: ``[n, k, 2*ds + da]`` rows ``[obs, act, next_obs]``, oldest first, zero rows
                for steps before the episode start.

        Returns:
            ``z [n, dz]``, or None for a context-free model.
        """
        ...

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Context, sample: bool = False
    ) -> Tensor:
        """One step of every ensemble member on its own block of rows.

        A model may hold more than z fixed: its ``planning_context(history)``, when it has one,
        is called instead of ``encode``, and what it returns reaches this method laid out per
        row (:func:`map_context`).

        Args:
            obs: ``[E, M, ds]``; row block ``e`` goes through member ``e``.
            act: ``[E, M, da]``.
            z: ``[E, M, dz]``, a :class:`PlanningContext` of such rows, or None.
            sample: draw from the predicted Gaussian instead of returning its mean.

        Returns:
            ``[E, M, ds]`` predicted next observations.
        """
        ...


@dataclass
class PlannerConfig:
    """Knobs of the MPC planner; defaults are the paper's."""

    horizon: int = 30
    """Planning horizon H (model steps per candidate action sequence)."""
    cem: CEMConfig = field(default_factory=CEMConfig)
    """Optimiser knobs (population = candidates per environment)."""
    particles: int = 20
    """Model rollouts per candidate; a candidate's score is the mean return over its particles.
    With ``sample=False`` the particles bound to one member are identical, so only one per member
    is computed (the same mean return, ``particles / E`` times cheaper)."""
    propagation: Literal["ts_inf", "mean"] = "ts_inf"
    """``"ts_inf"`` (PETS' TS-inf): each particle is bound to one ensemble member for the whole
    horizon (``particles`` must be a multiple of the ensemble size; 20 = 4 per member of 5).
    ``"mean"``: every step feeds each particle through all members and continues from the mean
    of their predictions."""
    sample: bool = False
    """Sample next observations from the predicted Gaussians (True) or use the means (False).
    Default False: the reference code plans on the means, and on a short real-time budget the
    sampling noise mostly adds variance to the candidates' scores; with means, the particles of
    one member coincide and ensemble disagreement alone carries the model uncertainty."""
    precision: Literal["float32", "bfloat16", "auto"] = "float32"
    """Number format of the model's matrix products during planning (states, rewards and the
    CEM stay float32). ``"bfloat16"`` runs them under ``torch.autocast``, which is faster on
    CPUs with AMX or AVX512-BF16 and on recent GPUs (measured in ``bench/README.md``), at about
    3 significant digits per product (tests/test_planning.py bounds the effect on candidate
    returns). ``"auto"``: bfloat16 where
    the hardware does it natively (see :func:`resolve_precision`), float32 elsewhere, where
    bfloat16 would be emulated and slower."""

    max_rows: int | Literal["auto"] | None = "auto"
    """Most model rows per ensemble member in one forward pass; environments beyond that are
    scored in consecutive chunks (the same numbers, computed in pieces). On a CPU in float32
    the activations of ~1000 rows stay in cache, so chunks of that size beat one large pass
    (``bench/planning_batched.py``, figures in ``bench/README.md``); bfloat16 and GPUs gain
    from large passes. ``"auto"``: 1024 for float32 on a CPU, no limit otherwise;
    None: no limit."""

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise ValueError(f"PlannerConfig.horizon must be >= 1, got {self.horizon}")
        if self.particles < 1:
            raise ValueError(f"PlannerConfig.particles must be >= 1, got {self.particles}")
        if self.propagation not in ("ts_inf", "mean"):
            raise ValueError(
                f"PlannerConfig.propagation must be 'ts_inf' or 'mean', got {self.propagation!r}"
            )
        if (
            self.max_rows is not None
            and self.max_rows != "auto"
            and (not isinstance(self.max_rows, int) or self.max_rows < 1)
        ):
            raise ValueError(
                f"PlannerConfig.max_rows must be a positive int, 'auto' or None, "
                f"got {self.max_rows!r}"
            )
        if self.precision not in ("float32", "bfloat16", "auto"):
            raise ValueError(
                "PlannerConfig.precision must be 'float32', 'bfloat16' or 'auto', "
                f"got {self.precision!r}"
            )


def resolve_precision(precision: str, device: torch.device) -> str:
    """``"auto"`` -> ``"bfloat16"`` where ``device`` multiplies bfloat16 natively (a CUDA GPU
    that supports it; a CPU with AMX tiles or AVX512-BF16), else ``"float32"``. Other values
    are returned unchanged."""
    if precision != "auto":
        return precision
    if device.type == "cuda":
        return "bfloat16" if torch.cuda.is_bf16_supported() else "float32"
    if device.type == "cpu":
        # Private probes of torch.cpu; a torch without them counts as no native bfloat16.
        probes = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
        native = any(getattr(torch.cpu, name, lambda: False)() for name in probes)
        return "bfloat16" if native else "float32"
    return "float32"


def _model_device(model: object) -> torch.device:
    """The device of a torch module's first parameter, CPU for anything else."""
    params = getattr(model, "parameters", None)
    if callable(params):
        for p in params():
            return p.device
    return torch.device("cpu")


class MPCAgent:
    """CEM-MPC agent for ``n`` environments planned in one batch.

    Args:
        model: the dynamics model (see :class:`PlanningModel`).
        reward_fn: known reward, batched over leading dims (e.g. ``FamilySpec.reward_fn``).
        action_low: ``[da]`` lower action bounds.
        action_high: ``[da]`` upper action bounds.
        cfg: planner knobs.
        seed: seed of the CEM draws (None: nondeterministic).
        device: where planning runs (None: the model's parameters' device, else CPU).
    """

    def __init__(
        self,
        model: PlanningModel,
        reward_fn: RewardFn,
        action_low: np.ndarray,
        action_high: np.ndarray,
        cfg: PlannerConfig | None = None,
        seed: int | None = None,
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
        low = torch.as_tensor(np.asarray(action_low, dtype=np.float32), device=self.device)
        high = torch.as_tensor(np.asarray(action_high, dtype=np.float32), device=self.device)
        self.act_dim = low.numel()
        generator = torch.Generator(device=self.device)
        if seed is None:
            generator.seed()
        else:
            generator.manual_seed(seed)
        self.optimizer = CEMOptimizer(
            cfg.cem,
            low.reshape(1, -1).expand(cfg.horizon, -1).contiguous(),
            high.reshape(1, -1).expand(cfg.horizon, -1).contiguous(),
            generator=generator,
        )
        self._plan: Tensor | None = None  # [n, H, da] warm start

    @property
    def plan(self) -> Tensor | None:
        """``[n, H, da]`` the warm start for the next step (None before the first ``reset``)."""
        return self._plan

    def reset(self, n_envs: int) -> None:
        """Start ``n_envs`` new episodes: forget the warm start."""
        self._plan = self.optimizer.middle.expand(n_envs, -1, -1).clone()

    @torch.inference_mode()
    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        """Plan and return the first action for every environment.

        Args:
            obs: ``[n, ds]`` current observations.
            history: ``[n, k, 2*ds + da]`` the last k real transitions (see
                :func:`ria_core.rollout.history_window`).

        Returns:
            ``[n, da]`` actions within the bounds.
        """
        obs_t = torch.as_tensor(np.asarray(obs), dtype=torch.float32, device=self.device)
        n = obs_t.shape[0]
        if self._plan is None or self._plan.shape[0] != n:
            self.reset(n)
        hist_t = torch.as_tensor(np.asarray(history), dtype=torch.float32, device=self.device)
        # Once per real step, fixed over the horizon. A model may hold more than z fixed
        # (TMCL: its chosen head) through an optional ``planning_context``.
        context = getattr(self.model, "planning_context", None)
        z = context(hist_t) if context is not None else self.model.encode(hist_t)
        plan = self.optimizer.optimize(lambda cand: self._returns(obs_t, z, cand), self._plan)
        # Shift by one step; the new last step starts from the middle of the bounds.
        tail = self.optimizer.middle[None, -1:].expand(n, -1, -1)
        self._plan = torch.cat([plan[:, 1:], tail], dim=1)
        return plan[:, 0].cpu().numpy()

    def _returns(self, obs: Tensor, z: Context, cand: Tensor) -> Tensor:
        """Mean model return of each candidate.

        Args:
            obs: ``[n, ds]`` start observations.
            z: ``[n, dz]``, a :class:`PlanningContext` of ``n`` rows, or None.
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
                    self._returns(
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
