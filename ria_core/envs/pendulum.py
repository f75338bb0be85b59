"""Pendulum family: gymnasium's Pendulum-v1 with its mass ``m`` and length ``l`` changed.

Dynamics (gymnasium's, g = 10, dt = 0.05, ``|u| <= 2``, ``|theta_dot| <= 8``), theta = 0 upright:
``theta_ddot = 3 g / (2 l) sin(theta) + 3 / (m l^2) u``. So the length sets the free swing's
frequency, and mass times length squared sets how strongly a torque accelerates it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.classic_control.pendulum import PendulumEnv

from ria_core.envs import settings as S
from ria_core.envs.spec import FamilySpec, positive

START_ANGLE = (7 * np.pi / 8, 9 * np.pi / 8)
"""Start angle range (rad): hanging down, within pi/8 of the bottom."""
START_SPEED = (-0.2, 0.2)
"""Start angular speed range (rad/s)."""
MAX_TORQUE = 2.0


class HangingStartPendulum(gym.Wrapper):
    """Pendulum-v1 that starts hanging down (the paper's start distribution), parameters settable.

    The start state is drawn from the wrapped env's ``np_random``, so ``reset(seed=...)`` fixes it.
    """

    def __init__(self, mass: float, length: float) -> None:
        super().__init__(PendulumEnv())
        self.set_params(mass, length)

    def set_params(self, mass: float, length: float) -> None:
        """Set the pendulum's mass and length (they take effect from the next step)."""
        self.env.unwrapped.m = float(mass)
        self.env.unwrapped.l = float(length)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        _, info = self.env.reset(seed=seed)
        base = self.env.unwrapped
        theta = base.np_random.uniform(*START_ANGLE)
        theta_dot = base.np_random.uniform(*START_SPEED)
        base.state = np.array([theta, theta_dot])
        # Same layout and dtype as Pendulum-v1's own observation.
        obs = np.array([np.cos(theta), np.sin(theta), theta_dot], dtype=np.float32)
        return obs, info


def pendulum_reward(obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """Pendulum-v1's reward ``-(theta^2 + 0.1 theta_dot^2 + 0.001 u^2)`` from the state *before*
    the step and the clipped torque.

    Args:
        obs: ``[..., 3]`` as ``[cos theta, sin theta, theta_dot]``.
        act: ``[..., 1]`` torque (clipped to [-2, 2] here, as the env does).
        next_obs: ``[..., 3]``, unused (the reward depends on the state before the step).

    Returns:
        ``[...]`` rewards.
    """
    del next_obs
    theta = torch.atan2(obs[..., 1], obs[..., 0])  # already normalised to [-pi, pi]
    theta_dot = obs[..., 2]
    u = act[..., 0].clamp(-MAX_TORQUE, MAX_TORQUE)
    return -(theta**2 + 0.1 * theta_dot**2 + 0.001 * u**2)


def _make(params: dict[str, float]) -> gym.Env:
    return HangingStartPendulum(params["mass"], params["length"])


def _set(env: gym.Env, params: dict[str, float]) -> None:
    env.set_params(params["mass"], params["length"])


def pendulum_spec() -> FamilySpec:
    """The pendulum family with the paper's train grid and the reference code's test groups."""
    test, groups = S.union_of_groups(S.PENDULUM_TEST_GROUPS)
    return FamilySpec(
        name="pendulum",
        param_names=("mass", "length"),
        train_settings=S.grid(S.PENDULUM_TRAIN),
        test_settings=test,
        test_groups=groups,
        episode_length=S.EPISODE_LENGTHS["pendulum"],
        obs_dim=3,
        act_dim=1,
        reward_fn=pendulum_reward,
        env_factory=_make,
        set_params=_set,
        validate_params=positive("pendulum", "mass", "length"),
        description="Pendulum-v1, mass and length scaled; starts hanging down",
    )
