"""Batched collection and history windows."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ria_core.envs import get_family
from ria_core.method.data import Trajectory
from ria_core.method.rollout import (
    Policy,
    RandomPolicy,
    collect,
    episode_seed,
    history_window,
    history_windows,
)
from ria_core.planning import CEMConfig, PlannerConfig, TruePendulumModel, model_agent

SPEC = get_family("pendulum")
LOW, HIGH = np.array([-2.0]), np.array([2.0])


class FeedbackPolicy:
    """Deterministic, state- and history-dependent; records what it was given."""

    def __init__(self) -> None:
        self.seen: list[tuple[np.ndarray, np.ndarray]] = []
        self.resets: list[int] = []

    def reset(self, n_envs: int) -> None:
        self.resets.append(n_envs)

    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        self.seen.append((obs.copy(), history.copy()))
        # The history term makes the trajectory depend on the window's content and order.
        u = -1.5 * obs[:, 1:2] - 0.3 * obs[:, 2:3] + 0.1 * history[:, :, 2].sum(1, keepdims=True)
        return np.clip(u, -2.0, 2.0) + 0.5 * np.sin(history[:, -1:, 0] * 3.0)


def _assert_same(a: list[Trajectory], b: list[Trajectory]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for field in ("obs", "act", "next_obs", "rew"):
            np.testing.assert_array_equal(getattr(x, field), getattr(y, field))
        assert (x.params, x.env_id, x.split) == (y.params, y.env_id, y.split)


def test_policies_follow_the_protocol():
    assert isinstance(RandomPolicy(LOW, HIGH), Policy)
    assert isinstance(FeedbackPolicy(), Policy)


def test_collect_shapes_and_metadata():
    trajs = collect("pendulum", "test", 3, RandomPolicy(LOW, HIGH, seed=0), seed=0)
    assert len(trajs) == 3
    settings = SPEC.settings("test")
    for traj in trajs:
        assert traj.obs.shape == (SPEC.episode_length, SPEC.obs_dim)
        assert traj.next_obs.shape == (SPEC.episode_length, SPEC.obs_dim)
        assert traj.act.shape == (SPEC.episode_length, SPEC.act_dim)
        assert traj.rew.shape == (SPEC.episode_length,)
        assert traj.obs.dtype == np.float32 and traj.rew.dtype == np.float64
        assert traj.split == "test"
        assert settings[traj.env_id] == traj.params
        # Consecutive steps chain, actions are in bounds, rewards are the family's.
        np.testing.assert_array_equal(traj.obs[1:], traj.next_obs[:-1])
        assert np.abs(traj.act).max() <= 2.0
        rew = SPEC.reward_fn(
            torch.tensor(traj.obs), torch.tensor(traj.act), torch.tensor(traj.next_obs)
        )
        np.testing.assert_allclose(rew.numpy(), traj.rew, rtol=1e-4, atol=1e-4)


def test_collect_is_deterministic_under_its_seed():
    def run(seed: int) -> list[Trajectory]:
        return collect("pendulum", "train", 4, RandomPolicy(LOW, HIGH, seed=7), seed=seed)

    first, again, other = run(3), run(3), run(4)
    _assert_same(first, again)
    assert not np.array_equal(first[0].obs, other[0].obs)
    # Episodes of one call get different settings/start states.
    assert not np.array_equal(first[0].obs[0], first[1].obs[0])


def test_collect_honours_env_ids():
    env_ids = [5, 0, 15, 5]
    trajs = collect("pendulum", "test", 4, FeedbackPolicy(), seed=0, env_ids=env_ids)
    settings = SPEC.settings("test")
    assert [t.env_id for t in trajs] == env_ids
    assert [t.params for t in trajs] == [settings[i] for i in env_ids]
    with pytest.raises(ValueError, match="env_ids has 2 entries but n_episodes=3"):
        collect("pendulum", "test", 3, FeedbackPolicy(), seed=0, env_ids=[0, 1])


def test_history_windows_passed_to_the_policy_match_stored_trajectories():
    k = 4
    policy = FeedbackPolicy()
    trajs = collect("pendulum", "train", 2, policy, seed=1, history_len=k)
    assert policy.resets == [2]
    assert len(policy.seen) == SPEC.episode_length
    for j, traj in enumerate(trajs):
        windows = history_windows(traj.obs, traj.act, traj.next_obs, k)
        assert windows.shape == (len(traj), k, 2 * SPEC.obs_dim + SPEC.act_dim)
        for t, (obs, hist) in enumerate(policy.seen):
            np.testing.assert_array_equal(obs[j], traj.obs[t])
            np.testing.assert_array_equal(hist[j], windows[t])
            np.testing.assert_array_equal(
                hist[j], history_window(traj.obs, traj.act, traj.next_obs, t, k)
            )


def test_history_window_by_hand():
    obs = np.arange(10, dtype=np.float32).reshape(5, 2)
    act = 100 + np.arange(5, dtype=np.float32).reshape(5, 1)
    next_obs = obs + 0.5
    row = [np.concatenate([obs[i], act[i], next_obs[i]]) for i in range(5)]
    zero = np.zeros(5, dtype=np.float32)
    np.testing.assert_array_equal(history_window(obs, act, next_obs, 0, 3), [zero, zero, zero])
    np.testing.assert_array_equal(history_window(obs, act, next_obs, 2, 3), [zero, row[0], row[1]])
    np.testing.assert_array_equal(
        history_window(obs, act, next_obs, 4, 3), [row[1], row[2], row[3]]
    )
    np.testing.assert_array_equal(
        history_window(obs, act, next_obs, 5, 3), [row[2], row[3], row[4]]
    )
    windows = history_windows(obs, act, next_obs, 3)
    for t in range(5):
        np.testing.assert_array_equal(windows[t], history_window(obs, act, next_obs, t, 3))
    assert history_windows(obs, act, next_obs, 0).shape == (5, 0, 5)


def test_batched_collection_equals_one_at_a_time():
    env_ids = [3, 3, 9]
    batched = collect("pendulum", "test", 3, FeedbackPolicy(), seed=11, env_ids=env_ids)
    single = collect(
        "pendulum", "test", 3, FeedbackPolicy(), seed=11, env_ids=env_ids, batch_size=1
    )
    _assert_same(batched, single)
    # The same episode alone, with its derived seed, is the same again.
    assert episode_seed(11, 2) != episode_seed(11, 1)
    # Same setting, different per-episode seeds -> different start states.
    assert not np.array_equal(batched[0].obs[0], batched[1].obs[0])


def test_batched_mpc_with_per_setting_oracle():
    """Plan two settings in one batch with the oracle that knows each episode's parameters."""
    env_ids = [0, 12]  # (m, l) = (0.2, 1.6) and (1.6, 0.2)
    settings = [SPEC.settings("test")[i] for i in env_ids]
    model = TruePendulumModel([s["mass"] for s in settings], [s["length"] for s in settings])
    cfg = PlannerConfig(
        horizon=15,
        cem=CEMConfig(population=60, elites=10, iterations=2, sampling="clip"),
        particles=1,
    )
    agent = model_agent(model, SPEC.reward_fn, LOW, HIGH, cfg, seed=0)
    trajs = collect("pendulum", "test", 2, agent, seed=0, env_ids=env_ids)
    random = collect(
        "pendulum", "test", 2, RandomPolicy(LOW, HIGH, seed=0), seed=0, env_ids=env_ids
    )
    for planned, rand in zip(trajs, random, strict=True):
        assert planned.episode_return > rand.episode_return + 300


def test_collect_max_steps_and_progress_bar(capsys):
    trajs = collect(
        "pendulum",
        "train",
        2,
        RandomPolicy(LOW, HIGH, seed=0),
        seed=0,
        max_steps=5,
        progress=True,
    )
    assert [len(t) for t in trajs] == [5, 5]
    assert "collect pendulum/train" in capsys.readouterr().err
    with pytest.raises(ValueError, match="max_steps must be >= 1, got 0"):
        collect("pendulum", "train", 1, RandomPolicy(LOW, HIGH), seed=0, max_steps=0)
