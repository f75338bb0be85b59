"""A wrapper that re-parameterises one of gymnasium's MuJoCo envs and redefines its reward.

Parameters are always set as *nominal value x scale*, with the nominal values copied when the
env is built, so that redrawing a setting at every reset never compounds earlier scales.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

SimReward = Callable[[Any, np.ndarray], float]
"""``sim_reward(data, act [da]) -> rew``: the reward from the simulator's ``MjData`` after the
step and the agent's action (float64)."""


# HalfCheetah's XML (shipped with gymnasium) uses a compiler attribute MuJoCo now deprecates;
# MuJoCo would print that and append it to a MUJOCO_LOG.TXT in the working directory.
_KNOWN_HARMLESS = ("compiler attribute 'settotalmass' is deprecated",)


@contextlib.contextmanager
def quiet_mujoco_warnings() -> Iterator[None]:
    """While building a model, drop the known-harmless deprecation and turn any other MuJoCo
    warning into a Python warning (instead of stdout and a log file in the working directory)."""

    def handler(msg: str) -> None:
        if not any(known in msg for known in _KNOWN_HARMLESS):
            warnings.warn(f"MuJoCo: {msg}", RuntimeWarning, stacklevel=2)

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


class ScaledMujocoEnv(gym.Wrapper):
    """One of gymnasium's MuJoCo envs with scalable masses/dampings and a maskable action.

    Args:
        gym_id: e.g. ``"HalfCheetah-v5"``; built without gymnasium's time limit (the family env
            truncates) and never rendered.
        sim_reward: the family's reward, computed from the simulator state (not from the
            observation), so that comparing it with the torch ``reward_fn`` is a real test.
        **gym_kwargs: passed to ``gymnasium.make`` (e.g. observation and termination flags).
    """

    def __init__(self, gym_id: str, sim_reward: SimReward, **gym_kwargs: Any) -> None:
        with quiet_mujoco_warnings():
            base = gym.make(gym_id, disable_env_checker=True, **gym_kwargs).unwrapped
        super().__init__(base)
        self._sim_reward = sim_reward
        model = base.model
        self.nominal_body_mass: np.ndarray = model.body_mass.copy()
        """``[nbody]`` masses as the XML defines them."""
        self.nominal_dof_damping: np.ndarray = model.dof_damping.copy()
        """``[nv]`` dampings as the XML defines them."""
        self.action_mask: np.ndarray = np.ones(base.action_space.shape, dtype=np.float64)
        """``[da]`` multiplied into the action before it reaches the simulator."""

    @property
    def body_names(self) -> list[str]:
        """Names of the model's bodies, in ``body_mass`` order (``world`` first)."""
        model = self.env.unwrapped.model
        return [model.body(i).name for i in range(model.nbody)]

    def scale(self, mass: float | np.ndarray = 1.0, damping: float | np.ndarray = 1.0) -> None:
        """Set ``body_mass = nominal x mass`` and ``dof_damping = nominal x damping``.

        Args:
            mass: scalar or ``[nbody]`` per-body factors.
            damping: scalar or ``[nv]`` per-dof factors.
        """
        model = self.env.unwrapped.model
        # In-place writes: the model's arrays are views the simulator reads every step.
        model.body_mass[:] = self.nominal_body_mass * mass
        model.dof_damping[:] = self.nominal_dof_damping * damping

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step with the agent's ``action [da]``; the simulator sees ``action * action_mask``."""
        act = np.asarray(action, dtype=np.float64)
        obs, _, terminated, truncated, info = self.env.step(act * self.action_mask)
        rew = float(self._sim_reward(self.env.unwrapped.data, act))
        # gymnasium's reward terms describe *its* reward, not this family's: drop them.
        info = {k: v for k, v in info.items() if not k.startswith("reward_")}
        return obs, rew, terminated, truncated, info
