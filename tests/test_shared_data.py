"""The shared-data protocol: one dataset per seed, the same for every method."""

from __future__ import annotations

import numpy as np
import pytest

from ria_core.experiment.shared_data import (
    NoisyOraclePolicy,
    collect_shared,
    shared_data_key,
    shared_data_path,
    shared_trajectories,
)
from ria_core.experiment.training import train
from ria_core.method.config import Config
from ria_core.method.data import TransitionDataset


def _config(**overrides) -> Config:
    base = dict(
        collect="shared",
        iterations=1,
        shared_random_episodes=2,
        shared_expert_episodes=1,
        epochs_per_iteration=1,
        eval_returns=False,
    )
    return Config.for_scale("smoke", **{**base, **overrides})


def _digest(trajs) -> str:
    ds = TransitionDataset()
    ds.add(trajs)
    return ds.digest()


def test_the_key_depends_on_the_data_knobs_not_the_method_or_budget():
    a = _config(method="ria")
    assert shared_data_key(a) == shared_data_key(_config(method="pets", epochs_per_iteration=3))
    assert shared_data_key(a) != shared_data_key(_config(seed=1))
    assert shared_data_key(a) != shared_data_key(_config(shared_noise=0.1))
    assert shared_data_key(a) != shared_data_key(_config(shared_expert_episodes=2))


def test_collection_is_deterministic_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("RIA_CACHE_DIR", str(tmp_path))
    cfg = _config()
    first = shared_trajectories(cfg)
    assert shared_data_path(cfg).exists()
    assert _digest(first) == _digest(shared_trajectories(cfg)) == _digest(collect_shared(cfg))
    assert len(first) == 3
    assert all(t.split == "train" for t in first)


def test_every_method_of_a_seed_trains_on_the_same_data(tmp_path, monkeypatch):
    monkeypatch.setenv("RIA_CACHE_DIR", str(tmp_path))
    digests = {
        m: train(_config(method=m), progress=False).dataset.digest()
        for m in ("pets", "known_params")
    }
    assert digests["pets"] == digests["known_params"]


def test_the_expert_is_told_the_settings_and_stays_in_the_action_box():
    cfg = _config(shared_noise=5.0)  # huge noise: every action must still be clipped
    policy = NoisyOraclePolicy(cfg, seed=0)
    with pytest.raises(RuntimeError, match="set_settings"):
        policy.act(np.zeros((1, 3), np.float32), np.zeros((1, 10, 7), np.float32))
    policy.set_settings(np.array([[1.0, 1.0]], np.float32))
    a = policy.act(np.array([[1.0, 0.0, 0.0]], np.float32), np.zeros((1, 10, 7), np.float32))
    assert a.shape == (1, 1) and -2.0 <= float(a[0, 0]) <= 2.0


def test_bad_shared_configs_are_refused_with_the_value():
    with pytest.raises(ValueError, match="iterations must be 1"):
        _config(iterations=2)
    with pytest.raises(ValueError, match="only the pendulum"):
        _config(env="halfcheetah")
    with pytest.raises(ValueError, match="shared_noise"):
        _config(shared_noise=-1.0)
