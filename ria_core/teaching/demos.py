"""Small teaching objects of chapters 3, 5 and 6 (and their research-record pages).

The chapters import these instead of defining functions of their own:

- chapter 3 (CDE and ACDE): :class:`LinearToy`, a model linear in everything whose ACDE has a
  closed form; :func:`acde_per_pair_loop`, the slow pair-by-pair reading of eq. 5 that the
  vectorised :func:`ria_core.method.intervention.acde` is timed against; :func:`best_time`;
- chapter 5 (training): :func:`config_field` (a dotted field of a ``Config``),
  :func:`collected_transitions` (the data a run collects) and :func:`networks_reached` (which
  networks a loss term trains, read from :func:`ria_core.analysis.gradient_flow.gradient_flow`);
- chapter 6 (planning): :class:`TwoBumps`, the 2-D objective CEM is shown on,
  :class:`RecordingObjective`, which keeps every population CEM scores, and
  :class:`CountingModel`, which counts a planning model's calls.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor


# ---------------------------------------------------------------------- chapter 3
@dataclass
class LinearToy:
    """The toy model ``mu = A s + B a + C z``: its CDE is ``C (z_i - z_j)`` at every state.

    ``A [D_s, D_s]``, ``B [D_s, D_a]``, ``C [D_s, D_z]``, float64.
    """

    A: Tensor
    B: Tensor
    C: Tensor

    @classmethod
    def random(cls, ds: int, da: int, dz: int, generator: torch.Generator | None = None):
        """Standard-normal matrices of the given sizes (``generator``: for repeatable draws)."""

        def draw(*shape: int) -> Tensor:
            return torch.randn(*shape, dtype=torch.float64, generator=generator)

        return cls(draw(ds, ds), draw(ds, da), draw(ds, dz))

    def mean_fn(self, obs: Tensor, act: Tensor, z: Tensor) -> Tensor:
        """``[R, D_s], [R, D_a], [R, D_z] -> [R, D_s]``, row by row (``acde``'s ``mean_fn``)."""
        return obs @ self.A.T + act @ self.B.T + z @ self.C.T

    def closed_form_acde(self, z: Tensor) -> Tensor:
        """``[B, D_z] -> [B, B]``: ``mean_c |[C (z_i - z_j)]_c|``, whatever the states."""
        diff = z[:, None, :] - z[None, :, :]
        return (diff @ self.C.T).abs().mean(dim=-1)


def acde_per_pair_loop(
    mean_fn: Callable[[Tensor, Tensor, Tensor], Tensor], obs: Tensor, act: Tensor, z: Tensor
) -> Tensor:
    """Eq. 5 pair by pair, two model calls per pair: the teaching baseline, not how
    ``ria_core`` computes it.

    ``obs [n_acde, D_s]``, ``act [n_acde, D_a]``, ``z [B, D_z]`` -> ``[B, B]``.
    """
    n_ctx = len(z)
    out = torch.zeros(n_ctx, n_ctx)
    for i in range(n_ctx):
        for j in range(i + 1, n_ctx):
            mu_i = mean_fn(obs, act, z[i].expand(len(obs), -1))
            mu_j = mean_fn(obs, act, z[j].expand(len(obs), -1))
            out[i, j] = out[j, i] = (mu_i - mu_j).abs().mean()
    return out


def best_time(fn: Callable[[], Any], repeats: int = 3) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn()``, in seconds (the least disturbed)."""
    times = []
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


# ---------------------------------------------------------------------- chapter 5
def config_field(config: Any, dotted: str) -> Any:
    """The value of ``config.a.b`` for ``dotted = "a.b"``."""
    value = config
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def collected_transitions(config: Any, episode_length: int) -> int:
    """Transitions a run of ``config`` collects, every episode lasting ``episode_length``."""
    return config.iterations * config.episodes_per_iteration * episode_length


def networks_reached(flow: Any, method: str, term: str) -> set[str]:
    """The networks that ``term`` of ``method`` sends a nonzero gradient to, from the table of
    :func:`ria_core.analysis.gradient_flow.gradient_flow`."""
    rows = flow[(flow["method"] == method) & (flow["term"] == term) & flow["reaches"]]
    return set(rows["network"])


# ---------------------------------------------------------------------- chapter 6
@dataclass
class TwoBumps:
    """Two Gaussian bumps on the plane: ``x [..., 2] -> [...]``, highest near ``peaks[0]``."""

    peaks: Tensor = field(default_factory=lambda: torch.tensor([[1.0, 0.8], [-1.0, -0.6]]))
    heights: Tensor = field(default_factory=lambda: torch.tensor([1.0, 0.7]))
    width: float = 0.5

    def __call__(self, x: Tensor) -> Tensor:
        sq = ((x[..., None, :] - self.peaks) ** 2).sum(-1)
        return (self.heights * torch.exp(-sq / self.width)).sum(-1)


@dataclass
class RecordingObjective:
    """Wraps an objective for ``CEMOptimizer.optimize`` with one problem (``cand [1, P, d] ->
    [1, P]``) and keeps a copy of every population it scores in ``populations``."""

    objective: Callable[[Tensor], Tensor]
    populations: list[Tensor] = field(default_factory=list)

    def __call__(self, cand: Tensor) -> Tensor:
        self.populations.append(cand[0].clone())
        return self.objective(cand)


class CountingModel:
    """Wraps a planning model (``ensemble_size``, ``planning_context``, ``predict_next_obs``)
    and counts its calls: ``context_calls``, and the leading shape of every prediction's rows in
    ``predict_rows``."""

    def __init__(self, model: Any):
        self.model, self.ensemble_size = model, model.ensemble_size
        self.context_calls, self.predict_rows = 0, []

    def planning_context(self, history: Any) -> Any:
        self.context_calls += 1
        return self.model.planning_context(history)

    def predict_next_obs(self, obs: Tensor, act: Tensor, z: Any, sample: bool = False) -> Tensor:
        self.predict_rows.append(tuple(obs.shape[:-1]))
        return self.model.predict_next_obs(obs, act, z, sample)
