"""The five MuJoCo families, built on gymnasium's v5 envs by changing physical parameters.

Every family uses a forward velocity read from the simulator's ``qvel[0]`` after the step
(gymnasium's own rewards use x-position differences, which the observation does not contain),
so the torch ``reward_fn`` can reproduce the env's reward from ``next_obs`` exactly.
None of them terminates early; gymnasium's default reset noise is kept.
"""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np
import torch

from ria_core.envs import settings as S
from ria_core.envs.mujoco_base import ScaledMujocoEnv
from ria_core.envs.spec import FamilySpec, positive

# Where qvel[0] (forward velocity) and qpos[2] (torso height) sit in each observation.
# HalfCheetah obs = qpos[1:] (8) + qvel (9); Ant = qpos[2:] (13) + qvel (14);
# Humanoid (slim) = qpos[2:] (22) + qvel (23); Hopper = qpos[1:] (5) + clip(qvel, +-10) (6).
HALFCHEETAH_VX = 8
ANT_VX = 13
HUMANOID_VX = 22
HUMANOID_HEIGHT = 0
HOPPER_VX = 5


def _sq(act: np.ndarray | torch.Tensor):
    return (act**2).sum(-1)


# ---- halfcheetah (mass x damping) and cripple_halfcheetah (one joint's action masked) -------


def halfcheetah_reward(
    obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor
) -> torch.Tensor:
    """``vx - 0.1 |a|^2`` with ``vx = next_obs[..., 8]`` (qvel[0]); shapes ``[..., 17]``,
    ``[..., 6]``, ``[..., 17]`` -> ``[...]``. For the cripple family ``act`` is the agent's
    (unmasked) action."""
    del obs
    return next_obs[..., HALFCHEETAH_VX] - 0.1 * _sq(act)


def _halfcheetah_sim_reward(data, act: np.ndarray) -> float:
    return data.qvel[0] - 0.1 * _sq(act)


def _make_halfcheetah(params: Mapping[str, float]) -> gym.Env:
    env = ScaledMujocoEnv("HalfCheetah-v5", _halfcheetah_sim_reward)
    _set_mass_damping(env, params)
    return env


def _set_mass_damping(env: gym.Env, params: Mapping[str, float]) -> None:
    env.scale(mass=params["mass"], damping=params["damping"])


def _validate_joint(params: Mapping[str, float]) -> None:
    joint = params["crippled_joint"]
    n = len(S.CRIPPLE_JOINT_NAMES)
    if not float(joint).is_integer() or not 0 <= joint < n:
        raise ValueError(
            f"family 'cripple_halfcheetah': crippled_joint={joint!r} is not allowed; it must be "
            f"an integer in 0..{n - 1} ({', '.join(S.CRIPPLE_JOINT_NAMES)})"
        )


def _make_cripple(params: Mapping[str, float]) -> gym.Env:
    env = ScaledMujocoEnv("HalfCheetah-v5", _halfcheetah_sim_reward)
    _set_cripple(env, params)
    return env


def _set_cripple(env: gym.Env, params: Mapping[str, float]) -> None:
    env.action_mask[:] = 1.0
    env.action_mask[int(params["crippled_joint"])] = 0.0


# ---- ant (two legs x m, two legs x 1/m) ----------------------------------------------------


def ant_reward(obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """``vx - 0.005 |a|^2 + 0.05`` with ``vx = next_obs[..., 13]``; ``[..., 27]``, ``[..., 8]``,
    ``[..., 27]`` -> ``[...]``."""
    del obs
    return next_obs[..., ANT_VX] - 0.005 * _sq(act) + 0.05


def _ant_sim_reward(data, act: np.ndarray) -> float:
    return data.qvel[0] - 0.005 * _sq(act) + 0.05


def ant_leg_bodies(env: ScaledMujocoEnv) -> list[list[int]]:
    """Body ids of each leg (the subtrees hanging off the torso), in the model's order."""
    model = env.unwrapped.model
    parent = model.body_parentid
    torso = model.body("torso").id
    legs: list[list[int]] = []
    for body in range(model.nbody):
        root = body
        while root != 0 and parent[root] != torso:
            root = parent[root]
        if root == 0 or body == torso:
            continue
        if root == body:
            legs.append([body])
        else:
            next(leg for leg in legs if leg[0] == root).append(body)
    return legs


def ant_mass_scale(env: ScaledMujocoEnv, leg_mass: float) -> np.ndarray:
    """``[nbody]`` factors: the first two legs x ``leg_mass``, the last two x ``1 / leg_mass``."""
    legs = ant_leg_bodies(env)
    if len(legs) != 4:
        raise RuntimeError(f"expected the ant to have 4 legs, found {len(legs)}: {legs}")
    factor = np.ones(env.unwrapped.model.nbody)
    for leg in legs[:2]:
        factor[leg] = leg_mass
    for leg in legs[2:]:
        factor[leg] = 1.0 / leg_mass
    return factor


def _make_ant(params: Mapping[str, float]) -> gym.Env:
    env = ScaledMujocoEnv(
        "Ant-v5",
        _ant_sim_reward,
        include_cfrc_ext_in_observation=False,
        terminate_when_unhealthy=False,
    )
    _set_ant(env, params)
    return env


def _set_ant(env: gym.Env, params: Mapping[str, float]) -> None:
    env.scale(mass=ant_mass_scale(env, params["leg_mass"]))


# ---- slim humanoid (whole-model mass x damping, reduced observation) ------------------------


def slim_humanoid_reward(
    obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor
) -> torch.Tensor:
    """``1.25 vx - 0.1 |a|^2 + 5 [1 < z < 2]`` with ``vx = next_obs[..., 22]`` (qvel[0]) and the
    torso height ``z = next_obs[..., 0]`` (qpos[2]); ``[..., 45]``, ``[..., 17]``, ``[..., 45]``
    -> ``[...]``."""
    del obs
    height = next_obs[..., HUMANOID_HEIGHT]
    alive = ((height > 1.0) & (height < 2.0)).to(next_obs.dtype)
    return 1.25 * next_obs[..., HUMANOID_VX] - 0.1 * _sq(act) + 5.0 * alive


def _humanoid_sim_reward(data, act: np.ndarray) -> float:
    height = data.qpos[2]
    return 1.25 * data.qvel[0] - 0.1 * _sq(act) + 5.0 * float(1.0 < height < 2.0)


def _make_humanoid(params: Mapping[str, float]) -> gym.Env:
    env = ScaledMujocoEnv(
        "Humanoid-v5",
        _humanoid_sim_reward,
        include_cinert_in_observation=False,
        include_cvel_in_observation=False,
        include_qfrc_actuator_in_observation=False,
        include_cfrc_ext_in_observation=False,
        terminate_when_unhealthy=False,
    )
    _set_mass_damping(env, params)
    return env


# ---- hopper (all masses x m) ---------------------------------------------------------------


def hopper_reward(obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """``vx + 1 - 0.001 |a|^2`` with ``vx = next_obs[..., 5]`` (qvel[0] clipped to +-10, as the
    observation holds it); ``[..., 11]``, ``[..., 3]``, ``[..., 11]`` -> ``[...]``."""
    del obs
    return next_obs[..., HOPPER_VX] + 1.0 - 0.001 * _sq(act)


def _hopper_sim_reward(data, act: np.ndarray) -> float:
    return float(np.clip(data.qvel[0], -10.0, 10.0)) + 1.0 - 0.001 * _sq(act)


def _make_hopper(params: Mapping[str, float]) -> gym.Env:
    env = ScaledMujocoEnv("Hopper-v5", _hopper_sim_reward, terminate_when_unhealthy=False)
    _set_hopper(env, params)
    return env


def _set_hopper(env: gym.Env, params: Mapping[str, float]) -> None:
    env.scale(mass=params["mass"])


# ---- specs ---------------------------------------------------------------------------------


def _spec(name: str, train: S.Grid, test_groups: list[S.Grid], **kwargs) -> FamilySpec:
    test, groups = S.union_of_groups(test_groups)
    return FamilySpec(
        name=name,
        param_names=tuple(train),
        train_settings=S.grid(train),
        test_settings=test,
        test_groups=groups,
        episode_length=S.EPISODE_LENGTHS[name],
        **kwargs,
    )


def mujoco_specs() -> list[FamilySpec]:
    """Specs of halfcheetah, cripple_halfcheetah, ant, slim_humanoid and hopper."""
    return [
        _spec(
            "halfcheetah",
            S.HALFCHEETAH_TRAIN,
            S.HALFCHEETAH_TEST_GROUPS,
            obs_dim=17,
            act_dim=6,
            reward_fn=halfcheetah_reward,
            env_factory=_make_halfcheetah,
            set_params=_set_mass_damping,
            validate_params=positive("halfcheetah", "mass", "damping"),
            description="HalfCheetah-v5, all body masses and all dof dampings scaled",
        ),
        _spec(
            "cripple_halfcheetah",
            S.CRIPPLE_HALFCHEETAH_TRAIN,
            S.CRIPPLE_HALFCHEETAH_TEST_GROUPS,
            obs_dim=17,
            act_dim=6,
            reward_fn=halfcheetah_reward,
            env_factory=_make_cripple,
            set_params=_set_cripple,
            validate_params=_validate_joint,
            description="HalfCheetah-v5 with one joint's action masked to zero",
        ),
        _spec(
            "ant",
            S.ANT_TRAIN,
            S.ANT_TEST_GROUPS,
            obs_dim=27,
            act_dim=8,
            reward_fn=ant_reward,
            env_factory=_make_ant,
            set_params=_set_ant,
            validate_params=positive("ant", "leg_mass"),
            description="Ant-v5, two legs' masses x m and the other two x 1/m",
        ),
        _spec(
            "slim_humanoid",
            S.SLIM_HUMANOID_TRAIN,
            S.SLIM_HUMANOID_TEST_GROUPS,
            obs_dim=45,
            act_dim=17,
            reward_fn=slim_humanoid_reward,
            env_factory=_make_humanoid,
            set_params=_set_mass_damping,
            validate_params=positive("slim_humanoid", "mass", "damping"),
            description="Humanoid-v5, observation qpos[2:] + qvel, mass and damping scaled",
        ),
        _spec(
            "hopper",
            S.HOPPER_TRAIN,
            S.HOPPER_TEST_GROUPS,
            obs_dim=11,
            act_dim=3,
            reward_fn=hopper_reward,
            env_factory=_make_hopper,
            set_params=_set_hopper,
            validate_params=positive("hopper", "mass"),
            description="Hopper-v5, all body masses scaled",
        ),
    ]
