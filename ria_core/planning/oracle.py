"""The true pendulum physics as a planning model: an upper bound for learned models."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor


class TruePendulumModel:
    """Gymnasium Pendulum-v1 physics in torch, a :class:`~ria_core.planning.PlanningModel`.

    ``newthdot = clip(thdot + (3 g / (2 l) sin th + 3 / (m l²) u) dt, ±max_speed)``,
    ``newth = th + newthdot dt``, with ``u`` clipped to ``±max_torque`` and ``th`` read back from
    ``[cos th, sin th]``.

    Two modes:
      * ``mass`` and ``length`` scalars: one known setting for every environment; ``encode``
        returns None, like a context-free model.
      * ``mass`` and ``length`` sequences of length n (one setting per environment planned at
        once): ``encode`` returns the true ``z = [mass, length]`` per environment, which the
        planner carries to ``predict_next_obs`` -- the "true label" oracle for batched
        evaluation over different settings.

    Args:
        mass: pendulum mass m (scalar or one per environment).
        length: pendulum length l (scalar or one per environment).
        ensemble_size: number of identical "members" E (so that "ts_inf" particle layouts
            written for an E-member ensemble run unchanged).
        g, dt, max_speed, max_torque: Pendulum-v1 constants.
    """

    def __init__(
        self,
        mass: float | Sequence[float] = 1.0,
        length: float | Sequence[float] = 1.0,
        ensemble_size: int = 1,
        g: float = 10.0,
        dt: float = 0.05,
        max_speed: float = 8.0,
        max_torque: float = 2.0,
    ) -> None:
        if ensemble_size < 1:
            raise ValueError(f"ensemble_size must be >= 1, got {ensemble_size}")
        self.ensemble_size = ensemble_size
        self.g, self.dt, self.max_speed, self.max_torque = g, dt, max_speed, max_torque
        mass_t = torch.as_tensor(mass, dtype=torch.float32)
        length_t = torch.as_tensor(length, dtype=torch.float32)
        if mass_t.shape != length_t.shape or mass_t.dim() > 1:
            raise ValueError("mass and length must both be scalars or both 1-D of one length")
        self.per_env = mass_t.dim() == 1
        self.mass, self.length = mass_t, length_t

    def planning_context(self, history: Tensor) -> Tensor | None:
        """``history [n, k, 2ds+da]`` (unused) -> ``z [n, 2]`` = true (mass, length), or None."""
        if not self.per_env:
            return None
        n = history.shape[0]
        if n != len(self.mass):
            raise ValueError(f"oracle holds {len(self.mass)} settings but got {n} environments")
        return torch.stack([self.mass, self.length], dim=-1).to(history)

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Tensor | None, sample: bool = False
    ) -> Tensor:
        """Exact next observation.

        Args:
            obs: ``[..., 3]`` observations ``[cos th, sin th, thdot]`` (``[E, M, 3]`` in planning).
            act: ``[..., 1]`` torques.
            z: ``[..., 2]`` per-row (mass, length) in per-environment mode; else None.
            sample: ignored (the physics is deterministic).

        Returns:
            ``[..., 3]`` next observations.
        """
        if z is not None:
            m, l = z[..., 0], z[..., 1]
        else:
            if self.per_env:
                raise ValueError("per-environment oracle needs z from encode()")
            # Plain floats: planning calls this thousands of times on small tensors.
            m, l = float(self.mass), float(self.length)
        th = torch.atan2(obs[..., 1], obs[..., 0])
        thdot = obs[..., 2]
        u = act[..., 0].clamp(-self.max_torque, self.max_torque)
        gravity = 3 * self.g / (2 * l) * self.dt
        torque = 3.0 / (m * l**2) * self.dt
        newthdot = thdot + gravity * torch.sin(th) + torque * u
        newthdot = newthdot.clamp(-self.max_speed, self.max_speed)
        newth = th + newthdot * self.dt
        return torch.stack([torch.cos(newth), torch.sin(newth), newthdot], dim=-1)
