"""Dataset, history windows and the segment sampler."""

import numpy as np
import pytest
import torch

from ria_core.method.data import SegmentSampler, Trajectory, TransitionDataset
from ria_core.method.rollout import history_windows


def _traj(T, env_id, seed):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(T, 3)).astype(np.float32)
    return Trajectory(
        obs=obs,
        act=rng.normal(size=(T, 1)).astype(np.float32),
        next_obs=(obs + 0.1).astype(np.float32),
        rew=rng.normal(size=T),
        params={"mass": 1.0},
        env_id=env_id,
        split="train",
    )


def test_history_matches_rollout_windows():
    ds = TransitionDataset(history_len=4)
    trajs = [_traj(12, 0, 0), _traj(9, 1, 1)]
    ds.add(trajs)
    for i, t in enumerate(trajs):
        want = history_windows(t.obs, t.act, t.next_obs, 4)
        start = ds.flat["offset"][i]
        got = ds.history(np.arange(start, start + len(t)))
        np.testing.assert_array_equal(got, want)
    # the very first step of an episode has an all-zero window
    assert not ds.history(np.array([0])).any()


def test_sampler_gives_positives_from_distinct_trajectories():
    ds = TransitionDataset(history_len=3)
    ds.add([_traj(20, i % 3, i) for i in range(6)])
    sampler = SegmentSampler(ds, batch_size=12, per_trajectory=4, rng=np.random.default_rng(0))
    idx = sampler.sample_index()
    batch = ds.batch(idx)
    trajs = batch.traj.numpy()
    assert len(set(trajs)) == 3
    assert all((trajs == t).sum() == 4 for t in set(trajs))
    same = batch.same_trajectory()
    assert same.shape == (12, 12) and bool(same.diagonal().all())
    assert int(same.sum()) == 3 * 16
    assert torch.equal(batch.same_environment(), batch.env_id[:, None] == batch.env_id[None, :])


def test_sampler_is_deterministic_and_epoch_length():
    ds = TransitionDataset()
    ds.add([_traj(50, 0, i) for i in range(4)])
    a = SegmentSampler(ds, 16, 4, np.random.default_rng(7))
    b = SegmentSampler(ds, 16, 4, np.random.default_rng(7))
    ea, eb = list(a.epoch()), list(b.epoch())
    assert len(ea) == 200 // 16
    assert all(np.array_equal(x, y) for x, y in zip(ea, eb, strict=True))
    assert len(list(a.epoch(max_steps=3))) == 3
    with pytest.raises(ValueError, match="multiple of per_trajectory"):
        SegmentSampler(ds, 10, 4, np.random.default_rng(0))


def test_save_load_roundtrip(tmp_path):
    ds = TransitionDataset(history_len=5)
    ds.add([_traj(7, 2, 0), _traj(5, 3, 1)])
    ds.save(tmp_path / "d.npz")
    again = TransitionDataset.load(tmp_path / "d.npz")
    assert again.history_len == 5 and again.n_trajectories == 2
    for a, b in zip(ds.trajectories, again.trajectories, strict=True):
        np.testing.assert_array_equal(a.obs, b.obs)
        assert a.params == b.params and a.env_id == b.env_id


def test_empty_dataset_error():
    with pytest.raises(ValueError, match="empty"):
        _ = TransitionDataset().flat
