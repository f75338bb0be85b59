"""A batched cross-entropy method (CEM) optimiser over box-bounded tensors.

It knows nothing of reinforcement learning: it maximises a black-box ``objective`` over tensors of
a fixed ``shape`` inside ``[lower, upper]``, for ``n`` independent problems at once (in MPC, one
problem per environment, each of shape ``[horizon, act_dim]``).

Sampling follows PETS (Chua et al., 2018): before each draw the variance is shrunk so that
``mean ± 2σ`` stays inside the bounds, then candidates are drawn from a normal truncated at ±2σ and
clipped to the bounds (the clip only guards against rounding), so every candidate is feasible.
As in PETS, a mean sitting exactly on a bound gets zero variance there and cannot leave it, and a
mean near a bound explores only a narrow band; start from inside the box (e.g. ``middle``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

Objective = Callable[[Tensor], Tensor]
"""``objective(candidates [n, population, *shape]) -> scores [n, population]``, higher is better."""


@dataclass
class CEMConfig:
    """Knobs of the cross-entropy method; defaults are the paper's (via PETS / CaDM)."""

    population: int = 200
    """Candidates drawn per problem and iteration."""
    elites: int = 50
    """Best candidates per problem whose mean and variance refit the sampling distribution."""
    iterations: int = 5
    """Refits per call to ``optimize`` (fewer if ``min_var`` stops it early)."""
    alpha: float = 0.1
    """Smoothing: ``new = alpha * old + (1 - alpha) * elite_fit``, for the mean and the variance."""
    init_var: float = 0.25
    """Initial variance in units of the squared half-range ``((upper - lower) / 2) ** 2``, i.e. the
    variance of a variable rescaled to [-1, 1]. 0.25 (σ = half the half-range) is the reference
    code's value for actions in [-1, 1], and equals PETS' ``(upper - lower) ** 2 / 16``."""
    sampling: Literal["pets", "clip"] = "pets"
    """How candidates respect the bounds. ``"pets"`` (the reference code, PETS): shrink σ so that
    ``mean ± 2σ`` fits, draw from a normal truncated at ±2σ; every draw is strictly feasible, but
    near a bound only a narrow band is explored and a mean on a bound cannot leave it.
    ``"clip"`` (as in iCEM): draw with the full σ, truncated at ±2σ, then clip to the bounds;
    clipped draws land exactly on the bounds, so bang-bang optima are reached quickly."""
    min_var: float = 0.0
    """Early stop: finish once every variance of every problem is below this (same units as
    ``init_var``). 0 disables it, so exactly ``iterations`` refits run (the reference code)."""

    def __post_init__(self) -> None:
        if self.population < 1:
            raise ValueError(f"CEMConfig.population must be >= 1, got {self.population}")
        if not 1 <= self.elites <= self.population:
            raise ValueError(
                f"CEMConfig.elites must be in [1, population={self.population}], got {self.elites}"
            )
        if self.iterations < 1:
            raise ValueError(f"CEMConfig.iterations must be >= 1, got {self.iterations}")
        if not 0.0 <= self.alpha < 1.0:
            raise ValueError(f"CEMConfig.alpha must be in [0, 1), got {self.alpha}")
        if not self.init_var > 0.0:
            raise ValueError(f"CEMConfig.init_var must be > 0, got {self.init_var}")
        if self.sampling not in ("pets", "clip"):
            raise ValueError(f"CEMConfig.sampling must be 'pets' or 'clip', got {self.sampling!r}")
        if not self.min_var >= 0.0:
            raise ValueError(f"CEMConfig.min_var must be >= 0, got {self.min_var}")


class CEMOptimizer:
    """Maximise an objective over ``n`` independent box-bounded problems at once.

    Args:
        cfg: the CEM knobs.
        lower: ``[*shape]`` lower bounds (shared by all problems).
        upper: ``[*shape]`` upper bounds, each strictly above ``lower``.
        generator: torch generator for the candidate draws (None: torch's global one). Sampling
            happens on the bounds' device, so a CUDA generator goes with CUDA bounds.
    """

    def __init__(
        self,
        cfg: CEMConfig,
        lower: Tensor,
        upper: Tensor,
        generator: torch.Generator | None = None,
    ) -> None:
        lower = torch.as_tensor(lower)
        upper = torch.as_tensor(upper, dtype=lower.dtype, device=lower.device)
        if not lower.is_floating_point():
            lower, upper = lower.float(), upper.float()
        if lower.shape != upper.shape:
            raise ValueError(
                f"lower and upper must have one shape, got {tuple(lower.shape)} and "
                f"{tuple(upper.shape)}"
            )
        if not bool((upper > lower).all()):
            raise ValueError("every upper bound must be strictly above its lower bound")
        self.cfg = cfg
        self.lower = lower
        self.upper = upper
        self.generator = generator
        self.shape = tuple(lower.shape)
        self._half_range_sq = ((upper - lower) / 2) ** 2

    @property
    def middle(self) -> Tensor:
        """``[*shape]`` the middle of the bounds (a neutral initial mean)."""
        return (self.lower + self.upper) / 2

    def _sample(self, mean: Tensor, var: Tensor) -> Tensor:
        """Feasible candidates ``[n, population, *shape]`` around ``mean [n, *shape]``."""
        if self.cfg.sampling == "pets":
            # Shrink σ so that mean ± 2σ is feasible: the truncated draw then stays in the box.
            room = torch.minimum(mean - self.lower, self.upper - mean).clamp_min(0.0)
            var = torch.minimum(var, (room / 2) ** 2)
        n = mean.shape[0]
        noise = torch.empty(
            (n, self.cfg.population, *self.shape), dtype=mean.dtype, device=mean.device
        )
        torch.nn.init.trunc_normal_(noise, 0.0, 1.0, -2.0, 2.0, generator=self.generator)
        cand = mean.unsqueeze(1) + noise * var.sqrt().unsqueeze(1)
        return torch.maximum(torch.minimum(cand, self.upper), self.lower)

    def optimize(self, objective: Objective, init_mean: Tensor) -> Tensor:
        """Run CEM from ``init_mean`` and return the final sampling mean.

        Args:
            objective: maps candidates ``[n, population, *shape]`` to scores ``[n, population]``
                (higher is better; NaN counts as worst). Called once per iteration, so it should
                evaluate all candidates of all problems in one go.
            init_mean: ``[n, *shape]`` starting means (e.g. a warm-started plan), clipped to
                the bounds.

        Returns:
            ``[n, *shape]`` the solution of each problem: the final mean, as in PETS (a smoothed
            average of elites, less noisy than the single best candidate), always within bounds.
        """
        if tuple(init_mean.shape[1:]) != self.shape:
            raise ValueError(f"init_mean must be [n, *{self.shape}], got {tuple(init_mean.shape)}")
        cfg = self.cfg
        lower, upper = self.lower, self.upper
        mean = torch.maximum(torch.minimum(init_mean.to(lower), upper), lower)
        var = (cfg.init_var * self._half_range_sq).expand_as(mean).clone()
        n = mean.shape[0]
        flat = math.prod(self.shape)
        for _ in range(cfg.iterations):
            cand = self._sample(mean, var)
            scores = objective(cand)
            if tuple(scores.shape) != (n, cfg.population):
                raise ValueError(
                    f"objective must return [n={n}, population={cfg.population}] scores, got "
                    f"{tuple(scores.shape)}"
                )
            scores = torch.nan_to_num(scores.to(mean.dtype), nan=-math.inf)
            idx = scores.topk(cfg.elites, dim=1).indices  # [n, elites]
            elites = cand.reshape(n, cfg.population, flat).gather(
                1, idx.unsqueeze(-1).expand(n, cfg.elites, flat)
            )
            fit_mean = elites.mean(dim=1).reshape_as(mean)
            fit_var = elites.var(dim=1, unbiased=False).reshape_as(mean)
            mean = cfg.alpha * mean + (1 - cfg.alpha) * fit_mean
            var = cfg.alpha * var + (1 - cfg.alpha) * fit_var
            if cfg.min_var > 0 and bool((var < cfg.min_var * self._half_range_sq).all()):
                break
        return torch.maximum(torch.minimum(mean, upper), lower)
