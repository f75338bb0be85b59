"""Gymnasium ids for the built-in families, e.g. ``gymnasium.make("ria_core/Pendulum-v0")``."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym

from ria_core.envs.family_env import FamilyEnv, make

GYM_IDS: dict[str, str] = {
    "ria_core/Pendulum-v0": "pendulum",
    "ria_core/HalfCheetah-v0": "halfcheetah",
    "ria_core/CrippleHalfCheetah-v0": "cripple_halfcheetah",
    "ria_core/Ant-v0": "ant",
    "ria_core/SlimHumanoid-v0": "slim_humanoid",
    "ria_core/Hopper-v0": "hopper",
}
"""Gymnasium id to family name."""


def make_from_gym(
    family: str,
    split: str = "train",
    seed: int | None = None,
    params: Mapping[str, float] | None = None,
    render_mode: str | None = None,
) -> FamilyEnv:
    """Entry point of the gymnasium ids; same arguments as ``ria_core.envs.make``."""
    if render_mode is not None:
        raise ValueError(f"render_mode={render_mode!r} is not supported; allowed: None")
    return make(family, split=split, seed=seed, params=params)


def register_gym_ids() -> None:
    """Register every id in ``GYM_IDS`` once (re-imports and reloads are no-ops)."""
    for gym_id, family in GYM_IDS.items():
        if gym_id in gym.registry:
            continue
        # No max_episode_steps: FamilyEnv truncates at the family's own episode length.
        gym.register(
            id=gym_id,
            entry_point="ria_core.envs.gym_ids:make_from_gym",
            kwargs={"family": family},
        )
