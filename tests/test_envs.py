"""Tests of ria_core.envs: the six dynamics families, their registry and the gymnasium ids."""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import warnings
from collections.abc import Iterator
from dataclasses import FrozenInstanceError
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import ria_core.envs as E
from ria_core.envs import settings as S
from ria_core.envs.mujoco_base import quiet_mujoco_warnings

TABLES = Path(__file__).resolve().parents[1] / ".." / "shared" / "paper" / "tables.json"
FAMILIES = E.BUILTIN_FAMILIES
MUJOCO = tuple(n for n in FAMILIES if n != "pendulum")

# gymnasium's checker gives general advice (normalised action boxes, finite observation bounds)
# that does not apply to these envs, whose spaces are gymnasium's own.
ADVICE = [
    ".*recommend using a symmetric and normalized space",
    ".*A Box observation space (minimum|maximum) value is",
]


@contextlib.contextmanager
def no_unexpected_warnings() -> Iterator[None]:
    """Turn every warning into an error, except gymnasium's generic advice (``ADVICE``)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for message in ADVICE:
            warnings.filterwarnings("ignore", message=message)
        yield


def rollout(
    env: gym.Env, actions: np.ndarray, seed: int, options: dict | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Run ``actions [T, da]`` from ``reset(seed)``; return ``obs [T+1, ds]`` and ``rew [T]``."""
    obs, _ = env.reset(seed=seed, options=options)
    all_obs, all_rew = [obs], []
    for act in actions:
        obs, rew, *_ = env.step(act)
        all_obs.append(obs)
        all_rew.append(rew)
    return np.array(all_obs), np.array(all_rew)


# ---- the paper's parameter lists ----------------------------------------------------------


@pytest.fixture(scope="module")
def tables() -> dict:
    if not TABLES.exists():
        pytest.skip("the paper's tables.json is not next to this repository (../shared/paper)")
    return json.loads(TABLES.read_text())["families"]


def _cross(lists: dict) -> list[dict]:
    """Independent cross product (first key slowest), to check the library's expansion."""
    out = [{}]
    for key, values in lists.items():
        out = [{**s, key: v} for s in out for v in values]
    return out


@pytest.mark.parametrize("name", FAMILIES)
def test_settings_equal_the_paper_table(tables: dict, name: str) -> None:
    table, spec = tables[name], E.get_family(name)
    assert list(spec.param_names) == table["varied"]
    assert spec.settings("train") == _cross(table["train"])
    assert spec.episode_length == table["episode_length"]
    assert S.TEST_SETS_PAPER[name] == table["test_paper"]
    # The reference code's test groups (cripple: one group per test joint).
    groups = table.get("test_reference_code") or [
        {"crippled_joint": [j]} for j in table["test_paper"]["crippled_joint"]
    ]
    expected = []
    for group in groups:
        expected += [s for s in _cross(group) if s not in expected]
    assert spec.settings("test") == expected
    test = spec.settings("test")
    assert [[test[i] for i in g] for g in spec.test_groups] == [_cross(g) for g in groups]
    # The groups only pair the paper's test values; they introduce none of their own.
    for key in spec.param_names:
        assert {s[key] for s in test} <= set(table["test_paper"][key])


@pytest.mark.parametrize("name", FAMILIES)
def test_test_settings_lie_outside_the_train_settings(name: str) -> None:
    spec = E.get_family(name)
    train = spec.settings("train")
    assert not [s for s in spec.settings("test") if s in train]
    every = sorted({i for g in spec.test_groups for i in g})
    assert every == list(range(len(spec.settings("test"))))


# ---- the gymnasium API ----------------------------------------------------------------------


@pytest.mark.parametrize("split", E.SPLITS)
@pytest.mark.parametrize("name", FAMILIES)
def test_check_env_passes(name: str, split: str) -> None:
    with no_unexpected_warnings():
        check_env(E.make(name, split, seed=0), skip_render_check=True)


@pytest.mark.parametrize("name", FAMILIES)
def test_spec_dims_match_the_env(name: str) -> None:
    spec, env = E.get_family(name), E.make(name, seed=0)
    obs, info = env.reset()
    assert env.observation_space.shape == obs.shape == (spec.obs_dim,)
    assert env.action_space.shape == (spec.act_dim,)
    assert set(info) >= {"params", "env_id"}
    assert spec.settings(env.split)[info["env_id"]] == info["params"] == env.params


def test_observation_layouts_hold_the_forward_velocity() -> None:
    """The torch rewards read qvel[0] (and humanoid's qpos[2]) at fixed observation indices."""
    from ria_core.envs import mujoco_families as M

    where = {
        "halfcheetah": M.HALFCHEETAH_VX,
        "cripple_halfcheetah": M.HALFCHEETAH_VX,
        "ant": M.ANT_VX,
        "slim_humanoid": M.HUMANOID_VX,
        "hopper": M.HOPPER_VX,
    }
    for name, index in where.items():
        env = E.make(name, seed=1)
        env.reset()
        for _ in range(5):
            obs, *_ = env.step(env.action_space.sample())
        data = env.base_env.data
        assert obs[index] == pytest.approx(np.clip(data.qvel[0], -10, 10), abs=1e-12), name
        if name == "slim_humanoid":
            assert obs[M.HUMANOID_HEIGHT] == data.qpos[2]


@pytest.mark.parametrize("name", FAMILIES)
def test_episodes_truncate_at_the_episode_length_and_never_terminate(name: str) -> None:
    spec, env = E.get_family(name), E.make(name, seed=3)
    env.reset()
    env.action_space.seed(3)
    for t in range(1, spec.episode_length + 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert terminated is False
        assert truncated is (t == spec.episode_length)


def test_pendulum_starts_hanging_down() -> None:
    env = E.make("pendulum", seed=0)
    for _ in range(50):
        obs, _ = env.reset()
        assert abs(math.atan2(obs[1], obs[0])) >= 7 * math.pi / 8 - 1e-6
        assert abs(obs[2]) <= 0.2


# ---- rewards --------------------------------------------------------------------------------


@pytest.mark.parametrize("split", E.SPLITS)
@pytest.mark.parametrize("name", FAMILIES)
def test_reward_fn_matches_the_env_reward(name: str, split: str) -> None:
    spec, env = E.get_family(name), E.make(name, split, seed=11)
    rng = np.random.default_rng(11)
    low, high = env.action_space.low, env.action_space.high
    obs_l, act_l, next_l, rew_l = [], [], [], []
    for _ in range(2):  # two episodes, so two settings
        obs, _ = env.reset()
        for _ in range(60):
            # Beyond the box as well: the env clips (pendulum) or MuJoCo clamps the control,
            # and the reward must still agree.
            act = rng.uniform(1.5 * low, 1.5 * high).astype(np.float32)
            next_obs, rew, *_ = env.step(act)
            obs_l.append(obs), act_l.append(act), next_l.append(next_obs), rew_l.append(rew)
            obs = next_obs

    def t(x: list) -> torch.Tensor:
        return torch.as_tensor(np.array(x), dtype=torch.float64)

    obs, act, next_obs, rew = t(obs_l), t(act_l), t(next_l), t(rew_l)
    pred = spec.reward_fn(obs, act, next_obs)
    assert pred.shape == rew.shape and pred.dtype == torch.float64
    torch.testing.assert_close(pred, rew, atol=1e-5, rtol=0)
    # Leading dims are arbitrary.
    folded = spec.reward_fn(obs.view(4, 30, -1), act.view(4, 30, -1), next_obs.view(4, 30, -1))
    torch.testing.assert_close(folded.reshape(-1), pred)
    if name == "slim_humanoid":
        # Random actions topple the humanoid: both sides of the alive bonus were compared.
        alive = (next_obs[:, 0] > 1) & (next_obs[:, 0] < 2)
        assert alive.any() and not alive.all()


def test_pendulum_reward_clips_the_torque() -> None:
    spec = E.get_family("pendulum")
    obs = torch.tensor([[1.0, 0.0, 0.0]], dtype=torch.float64)  # upright, at rest
    rew = spec.reward_fn(obs, torch.tensor([[5.0]], dtype=torch.float64), obs)
    assert rew.item() == pytest.approx(-0.001 * 2.0**2)


# ---- physics: parameters change the dynamics as they should --------------------------------


def _pendulum_period(length: float, seed: int) -> float:
    """Free-swing period (s) from zero crossings of the angle about the bottom."""
    env = E.make("pendulum", params={"mass": 1.0, "length": length})
    obs, _ = rollout(env, np.zeros((200, 1), np.float32), seed=seed)
    angle = np.arctan2(-obs[:, 1], -obs[:, 0])  # theta - pi, in (-pi, pi]: small swings
    crossings = np.flatnonzero(np.sign(angle[1:]) != np.sign(angle[:-1]))
    return 2 * float(np.mean(np.diff(crossings))) * 0.05


@pytest.mark.parametrize("seed", range(4))
def test_longer_pendulum_swings_slower(seed: int) -> None:
    periods = [_pendulum_period(length, seed) for length in (0.5, 1.0, 1.8)]
    assert periods[0] < periods[1] < periods[2]
    # Gym's pendulum is a rod: small-angle period 2 pi sqrt(2 l / (3 g)), g = 10.
    for length, period in zip((0.5, 1.0, 1.8), periods, strict=True):
        assert period == pytest.approx(2 * math.pi * math.sqrt(2 * length / 30), rel=0.05)


def test_heavier_pendulum_responds_less_to_torque() -> None:
    """One step of torque u changes theta_dot by 3 u dt / (m l^2) more than no torque does."""
    gains = []
    for mass in (0.5, 1.5):
        env = E.make("pendulum", params={"mass": mass, "length": 1.0})
        pushed, _ = rollout(env, np.array([[1.0]], np.float32), seed=4)
        free, _ = rollout(env, np.array([[0.0]], np.float32), seed=4)
        gains.append(pushed[1, 2] - free[1, 2])
    assert gains[0] == pytest.approx(3 * 1.0 * 0.05 / 0.5, rel=1e-4)
    assert gains[1] == pytest.approx(3 * 1.0 * 0.05 / 1.5, rel=1e-4)


@pytest.mark.parametrize("joint", range(6))
def test_higher_damping_slows_a_halfcheetah_joint(joint: int) -> None:
    act = np.zeros((1, 6), np.float32)
    act[0, joint] = 1.0
    speeds = []
    for damping in (0.2, 1.0, 1.8):
        env = E.make("halfcheetah", params={"mass": 1.0, "damping": damping})
        obs, _ = rollout(env, act, seed=joint)
        speeds.append(obs[1, 11 + joint])  # obs = qpos[1:] (8) + qvel (9): joints from 11
    assert 0 < speeds[2] < speeds[1] < speeds[0]


@pytest.mark.parametrize("joint", [0, 3, 5])
def test_a_crippled_joint_has_no_effect(joint: int) -> None:
    env = E.make("cripple_halfcheetah", "test", params={"crippled_joint": joint})
    rng = np.random.default_rng(joint)
    act = rng.uniform(-1, 1, (40, 6)).astype(np.float32)
    other = act.copy()
    other[:, joint] = rng.uniform(-1, 1, 40)
    obs_a, _ = rollout(env, act, seed=1)
    obs_b, _ = rollout(env, other, seed=1)
    np.testing.assert_array_equal(obs_a, obs_b)
    # ... whereas the same change on a healthy joint does change the trajectory.
    healthy = (joint + 1) % 6
    other = act.copy()
    other[:, healthy] = rng.uniform(-1, 1, 40)
    obs_c, _ = rollout(env, other, seed=1)
    assert np.abs(obs_a - obs_c).max() > 1e-2


def _expected_factors(name: str, params: dict, nbody: int) -> tuple[np.ndarray, float]:
    """Per-body mass factors and the damping factor, written out from the family definitions."""
    if name == "ant":
        m = params["leg_mass"]
        assert nbody == 14  # world, torso, then three bodies per leg
        return np.array([1.0, 1.0] + [m] * 6 + [1 / m] * 6), 1.0
    if name == "cripple_halfcheetah":
        return np.ones(nbody), 1.0
    return np.full(nbody, params["mass"]), params.get("damping", 1.0)


GYM_BASE = {
    "halfcheetah": "HalfCheetah-v5",
    "cripple_halfcheetah": "HalfCheetah-v5",
    "ant": "Ant-v5",
    "slim_humanoid": "Humanoid-v5",
    "hopper": "Hopper-v5",
}
"""The gymnasium env each MuJoCo family is built on (for its nominal, XML-defined values)."""


@pytest.mark.parametrize("name", MUJOCO)
def test_parameters_are_set_from_nominal_values_never_compounded(name: str) -> None:
    with quiet_mujoco_warnings():
        nominal = gym.make(GYM_BASE[name]).unwrapped.model
    mass0, damping0 = nominal.body_mass.copy(), nominal.dof_damping.copy()
    for split in E.SPLITS:
        env = E.make(name, split, seed=5)
        seen = set()
        for _ in range(25):
            _, info = env.reset()
            seen.add(info["env_id"])
            model = env.base_env.model
            factors, damping = _expected_factors(name, info["params"], model.nbody)
            np.testing.assert_allclose(model.body_mass, mass0 * factors, rtol=1e-12)
            np.testing.assert_allclose(model.dof_damping, damping0 * damping, rtol=1e-12)
        assert len(seen) > 1  # the draws did change the setting


def test_ant_scales_the_first_two_legs_up_and_the_last_two_down() -> None:
    env = E.make("ant", params={"leg_mass": 0.5})
    env.reset(seed=0)
    names = [env.base_env.model.body(i).name for i in range(env.base_env.model.nbody)]
    assert names[2] == "front_left_leg" and names[5] == "front_right_leg"
    assert names[8] == "back_leg" and names[11] == "right_back_leg"
    with quiet_mujoco_warnings():
        nominal = gym.make("Ant-v5").unwrapped.model.body_mass
    ratio = env.base_env.model.body_mass[1:] / nominal[1:]
    np.testing.assert_allclose(ratio, [1.0] + [0.5] * 6 + [2.0] * 6)


# ---- seeding ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["pendulum", "hopper", "cripple_halfcheetah"])
def test_same_seed_same_draws_and_trajectories(name: str) -> None:
    def episodes(env: gym.Env) -> tuple[list[int], list[np.ndarray]]:
        ids, trajectories = [], []
        act = np.random.default_rng(0).uniform(-1, 1, (20, env.action_space.shape[0]))
        for _ in range(8):
            obs, info = env.reset()
            ids.append(info["env_id"])
            trajectories.append(np.array([obs] + [env.step(a)[0] for a in act]))
        return ids, trajectories

    ids_a, traj_a = episodes(E.make(name, seed=42))
    ids_b, traj_b = episodes(E.make(name, seed=42))
    assert ids_a == ids_b
    for a, b in zip(traj_a, traj_b, strict=True):
        np.testing.assert_array_equal(a, b)
    ids_c, traj_c = episodes(E.make(name, seed=43))
    assert ids_c != ids_a or any(
        not np.array_equal(a, c) for a, c in zip(traj_a, traj_c, strict=True)
    )


def test_reset_seed_reseeds_the_parameter_draws() -> None:
    env = E.make("pendulum", seed=1)
    for _ in range(5):
        env.reset()
    draws = [env.reset(seed=9)[1]["env_id"]] + [env.reset()[1]["env_id"] for _ in range(5)]
    fresh = E.make("pendulum", seed=9)
    assert draws == [fresh.reset()[1]["env_id"] for _ in range(6)]


def test_the_generator_is_default_rng_of_the_seed() -> None:
    env = E.make("hopper", seed=np.int64(12))
    assert env.np_random_seed == 12  # reading it must not reseed
    expected = np.random.default_rng(12)
    assert env.np_random.integers(1000, size=5).tolist() == expected.integers(1000, size=5).tolist()


def test_draws_cover_the_split_uniformly() -> None:
    env = E.make("hopper", "test", seed=0)
    counts = np.bincount([env.reset()[1]["env_id"] for _ in range(400)], minlength=4)
    assert counts.min() > 60  # expected 100 each


def test_pinned_settings() -> None:
    env = E.make("pendulum", "test", seed=0)
    spec = E.get_family("pendulum")
    _, info = env.reset(options={"env_id": 5})
    assert info["env_id"] == 5 and info["params"] == spec.settings("test")[5]
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert info["params"] == spec.settings("test")[5]
    _, info = env.reset(options={"params": {"mass": 0.3, "length": 2.0}})
    assert info["env_id"] == -1 and env.base_env.m == 0.3 and env.base_env.l == 2.0
    pinned = E.make("pendulum", "train", params={"mass": 1.0, "length": 1.25})
    ids = {pinned.reset()[1]["env_id"] for _ in range(5)}
    assert ids == {spec.settings("train").index({"mass": 1.0, "length": 1.25})}


# ---- errors -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"name": "nope"}, KeyError, r"unknown family 'nope'.*pendulum"),
        ({"name": "pendulum", "split": "val"}, ValueError, r"unknown split 'val'.*'train'"),
        (
            {"name": "pendulum", "params": {"mass": -1.0, "length": 1.0}},
            ValueError,
            r"mass=-1.0 is not allowed; mass must be > 0",
        ),
        (
            {"name": "pendulum", "params": {"mass": 1.0, "length": 0.0}},
            ValueError,
            r"length=0.0 is not allowed",
        ),
        (
            {"name": "halfcheetah", "params": {"mass": 1.0, "damping": 0}},
            ValueError,
            r"damping=0 is not allowed",
        ),
        (
            {"name": "cripple_halfcheetah", "params": {"crippled_joint": 6}},
            ValueError,
            r"crippled_joint=6 is not allowed.*0\.\.5",
        ),
        (
            {"name": "cripple_halfcheetah", "params": {"crippled_joint": 1.5}},
            ValueError,
            r"crippled_joint=1.5 is not allowed",
        ),
        (
            {"name": "pendulum", "params": {"mass": 1.0}},
            ValueError,
            r"\['mass'\] do not match the family's parameters \['mass', 'length'\]",
        ),
        (
            {"name": "hopper", "params": {"mass": float("nan")}},
            ValueError,
            r"mass=nan must be a finite number",
        ),
    ],
)
def test_bad_inputs_raise_clear_errors(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        E.make(**kwargs)


def test_bad_reset_and_step_calls_raise_clear_errors() -> None:
    env = E.make("pendulum", "test")
    with pytest.raises(RuntimeError, match=r"reset\(\) before step"):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match=r"env_id=16 is outside 0\.\.15"):
        env.reset(options={"env_id": 16})
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['mass'\].*env_id"):
        env.reset(options={"mass": 1.0})
    with pytest.raises(KeyError, match=r"unknown family 'Pendulum'"):
        E.get_family("Pendulum")
    with pytest.raises(ValueError, match=r"unknown split 'validation'"):
        E.get_family("pendulum").settings("validation")
    with pytest.raises(ValueError, match=r"render_mode='human' is not supported"):
        gym.make("ria_core/Pendulum-v0", render_mode="human")


def test_registering_a_name_twice_is_an_error() -> None:
    spec = E.get_family("pendulum")
    with pytest.raises(ValueError, match=r"family 'pendulum' is already registered"):
        E.register_family(spec)
    assert E.register_family(spec, overwrite=True) is spec
    with pytest.raises(FrozenInstanceError):
        spec.episode_length = 3


# ---- custom families and gymnasium ids ----------------------------------------------------


class PointMass(gym.Env):
    """A 1-D point mass pushed by a force: ``v += u / m * dt``, ``x += v * dt``."""

    metadata = {"render_modes": []}

    def __init__(self, mass: float) -> None:
        self.mass = mass
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state = self.np_random.uniform(-1, 1, 2)
        return self.state.copy(), {}

    def step(self, action):
        x, v = self.state
        v = v + float(action[0]) / self.mass * 0.1
        self.state = np.array([x + v * 0.1, v])
        return self.state.copy(), -float(self.state[0] ** 2), False, False, {}


def point_mass_reward(obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor):
    return -(next_obs[..., 0] ** 2)


@pytest.fixture
def point_mass() -> E.FamilySpec:
    spec = E.FamilySpec(
        name="test_point_mass",
        param_names=("mass",),
        train_settings=[{"mass": 1.0}, {"mass": 2.0}],
        test_settings=[{"mass": 5.0}],
        episode_length=7,
        obs_dim=2,
        act_dim=1,
        reward_fn=point_mass_reward,
        env_factory=lambda params: PointMass(params["mass"]),
    )
    E.register_family(spec)
    yield spec
    E.unregister_family(spec.name)


def test_a_custom_family_round_trips_through_make(point_mass: E.FamilySpec) -> None:
    assert "test_point_mass" in E.families()
    env = E.make("test_point_mass", seed=0)
    with no_unexpected_warnings():
        check_env(env, skip_render_check=True)
    masses = set()
    for _ in range(10):
        obs, info = env.reset()
        masses.add(info["params"]["mass"])
        assert env.base_env.mass == info["params"]["mass"]  # rebuilt for each new setting
        for _ in range(7):
            next_obs, rew, _, truncated, info = env.step(np.array([0.5], np.float32))
            pred = point_mass.reward_fn(torch.as_tensor(obs), None, torch.as_tensor(next_obs))
            assert pred.item() == rew
            obs = next_obs
        assert truncated
    assert masses == {1.0, 2.0}
    assert E.make("test_point_mass", "test").reset()[1]["params"] == {"mass": 5.0}


def test_custom_families_are_cleaned_up() -> None:
    assert "test_point_mass" not in E.families()
    assert list(E.families())[:6] == list(FAMILIES)


def test_a_bad_custom_family_is_refused() -> None:
    with pytest.raises(ValueError, match=r"test_groups index 3 is outside 0\.\.0"):
        E.FamilySpec(
            name="bad",
            param_names=("mass",),
            train_settings=[{"mass": 1.0}],
            test_settings=[{"mass": 2.0}],
            test_groups=[[3]],
            episode_length=5,
            obs_dim=2,
            act_dim=1,
            reward_fn=point_mass_reward,
            env_factory=lambda params: PointMass(params["mass"]),
        )


@pytest.mark.parametrize(("gym_id", "name"), list(E.GYM_IDS.items()))
def test_gymnasium_ids(gym_id: str, name: str) -> None:
    env = gym.make(gym_id, split="test", seed=0)
    _, info = env.reset()
    assert info["params"] in E.get_family(name).settings("test")
    env.step(env.action_space.sample())


def test_reimport_does_not_fail() -> None:
    importlib.reload(E)
    assert set(FAMILIES) <= set(E.families())
    assert set(E.GYM_IDS) <= set(gym.registry)
