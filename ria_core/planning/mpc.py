"""Model-predictive control with CEM: plan, act, shift the plan.

At every real step the agent asks its score function for the step's scores (the score function
holds what the model keeps fixed over the horizon, z say), optimises an action sequence of
``horizon`` steps for every environment at once with :class:`CEMOptimizer`, executes the first
action and keeps the rest (shifted) as the next step's warm start. The agent sees no model: what
turns candidates into scores is a :class:`Scorer`, for a dynamics model
:class:`ria_core.planning.scoring.ModelScorer` (``make_agent`` in :mod:`ria_core.method.factory`
builds both).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
import torch
from torch import Tensor

from ria_core.planning.cem import CEMConfig, CEMOptimizer

ScoreFn = Callable[[Tensor], Tensor]
"""``score(cand [n, P, H, da]) -> [n, P]``: the predicted return of every candidate action
sequence of every environment, from the current step (higher is better)."""


@runtime_checkable
class Scorer(Protocol):
    """What the MPC agent plans with: a score function for each real step."""

    device: torch.device
    """Where the candidates' scores are computed (the agent's tensors live there too)."""

    def __call__(self, obs: Tensor, history: Tensor) -> ScoreFn:
        """The score function of the step at ``obs [n, ds]`` after the real transitions
        ``history [n, k, 2*ds + da]`` (oldest first, zero rows before the episode start)."""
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


class MPCAgent:
    """CEM-MPC agent for ``n`` environments planned in one batch.

    Args:
        score: the score function of each step (see :class:`Scorer`).
        action_low: ``[da]`` lower action bounds.
        action_high: ``[da]`` upper action bounds.
        cfg: planner knobs (the agent reads ``horizon`` and ``cem``; the scorer the rest).
        seed: seed of the CEM draws (None: nondeterministic).
    """

    def __init__(
        self,
        score: Scorer,
        action_low: np.ndarray,
        action_high: np.ndarray,
        cfg: PlannerConfig | None = None,
        seed: int | None = None,
    ) -> None:
        self.score = score
        self.cfg = cfg = cfg if cfg is not None else PlannerConfig()
        self.device = score.device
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

    def set_settings(self, params: np.ndarray | None) -> None:
        """Pass the episodes' true parameters ``[n, P]`` to a scorer that reads them (the
        known-parameters control's); other scorers ignore them."""
        setter = getattr(self.score, "set_settings", None)
        if setter is not None:
            setter(params)

    @torch.inference_mode()
    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        """Plan and return the first action for every environment.

        Args:
            obs: ``[n, ds]`` current observations.
            history: ``[n, k, 2*ds + da]`` the last k real transitions (see
                :func:`ria_core.method.rollout.history_window`).

        Returns:
            ``[n, da]`` actions within the bounds.
        """
        obs_t = torch.as_tensor(np.asarray(obs), dtype=torch.float32, device=self.device)
        n = obs_t.shape[0]
        if self._plan is None or self._plan.shape[0] != n:
            self.reset(n)
        hist_t = torch.as_tensor(np.asarray(history), dtype=torch.float32, device=self.device)
        plan = self.optimizer.optimize(self.score(obs_t, hist_t), self._plan)
        # Shift by one step; the new last step starts from the middle of the bounds.
        tail = self.optimizer.middle[None, -1:].expand(n, -1, -1)
        self._plan = torch.cat([plan[:, 1:], tail], dim=1)
        return plan[:, 0].cpu().numpy()
