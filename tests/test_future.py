"""The future segment (Algorithm 1's tau_{t:M}): alignment, and M = 1 is the one-step objective."""

import numpy as np
import pytest
import torch

from ria_core import Config, train
from ria_core.method.data import SegmentSampler, Trajectory, TransitionDataset
from ria_core.method.losses import gaussian_nll
from ria_core.method.methods import get_method
from ria_core.method.objective import compute_losses


def _dataset(lengths=(12, 9), ds=2, da=1, history_len=3):
    """Trajectories whose obs encode (trajectory, step): obs[t] = [100 * traj + t, -t]."""
    trajs = []
    for i, T in enumerate(lengths):
        t = np.arange(T, dtype=np.float32)
        obs = np.stack([100 * i + t, -t], axis=1)
        trajs.append(
            Trajectory(
                obs=obs,
                act=(t[:, None] / 10).astype(np.float32) * np.ones((1, da), np.float32),
                next_obs=obs + 1,
                rew=np.zeros(T, np.float32),
                params={"mass": 1.0},
                env_id=i,
                split="train",
            )
        )
    data = TransitionDataset(history_len=history_len)
    data.add(trajs)
    return data


def test_future_segment_alignment_on_a_hand_built_batch():
    data = _dataset()
    # Flat index 4 is trajectory 0, step 4; flat index 12 + 2 = 14 is trajectory 1, step 2.
    b = data.batch(np.array([4, 14]), future_length=3)
    assert b.future_obs.shape == (2, 3, 2) and b.future_act.shape == (2, 3, 1)
    assert b.future_obs[:, :, 0].tolist() == [[4, 5, 6], [102, 103, 104]]
    assert torch.equal(b.future_obs[:, 0], b.obs)
    assert torch.equal(b.future_next_obs, b.future_obs + 1)
    # The history window is still the k transitions BEFORE t: steps 1, 2, 3 of trajectory 0.
    assert b.history[0, :, 0].tolist() == [1, 2, 3]
    obs, act, next_obs = b.future_rows()  # sample-major rows, as z.repeat_interleave(M)
    assert obs[:, 0].tolist() == [4, 5, 6, 102, 103, 104]
    assert act.shape == (6, 1) and next_obs.shape == (6, 2)


def test_future_segment_never_crosses_a_trajectory_end():
    data = _dataset()
    with pytest.raises(ValueError, match="fewer than future_length=3"):
        data.batch(np.array([10]), future_length=3)  # step 10 of 12: 2 transitions left
    sampler = SegmentSampler(data, 8, 4, np.random.default_rng(0), future_length=4)
    f = data.flat
    lengths = np.array([len(t) for t in data.trajectories])
    for _ in range(50):
        index = sampler.sample_index()
        assert (f["t"][index] + 4 <= lengths[f["traj"][index]]).all()
        data.batch(index, future_length=4)  # never raises


def test_m1_sampler_draws_todays_batches():
    data = _dataset((40, 40, 40))
    a = SegmentSampler(data, 8, 4, np.random.default_rng(3))
    b = SegmentSampler(data, 8, 4, np.random.default_rng(3), future_length=1)
    for _ in range(10):
        assert np.array_equal(a.sample_index(), b.sample_index())


@pytest.fixture(scope="module")
def trained():
    cfg = Config.for_scale(
        "smoke",
        method="ria",
        iterations=1,
        episodes_per_iteration=4,
        collect="random",
        epochs_per_iteration=2,
        acde_states=None,
        acde_members=None,
    )
    return train(cfg, progress=False)


@pytest.mark.parametrize("method", ["ria", "cadm", "tmcl", "true_label"])
def test_m1_reproduces_the_one_step_losses_exactly(trained, method):
    cfg = trained.config.replace(method=method)
    torch.manual_seed(0)
    from ria_core.method.factory import build_model

    model = build_model(cfg)
    model.fit_normalizers(trained.dataset)
    index = SegmentSampler(trained.dataset, 32, 8, np.random.default_rng(0)).sample_index()
    plain = trained.dataset.batch(index)  # no future segment gathered: the one-step batch
    with_m1 = trained.dataset.batch(index, future_length=1)
    spec = get_method(method)
    a = compute_losses(model, plain, spec, cfg, torch.Generator().manual_seed(1))
    b = compute_losses(model, with_m1, spec, cfg, torch.Generator().manual_seed(1))
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_nll_with_m_is_the_mean_over_the_segment_with_one_z(trained):
    model, data = trained.model, trained.dataset
    cfg = trained.config.replace(method="no_intervention", future_length=3)
    index = SegmentSampler(data, 32, 8, np.random.default_rng(0), 3).sample_index()
    batch = data.batch(index, future_length=3)
    with torch.no_grad():
        terms = compute_losses(model, batch, get_method("ria"), cfg)
        z = model.encode(batch.history)  # one z per window, tiled over the segment
        per_m = []
        for m in range(3):
            obs, act = batch.future_obs[:, m], batch.future_act[:, m]
            mean, log_var = model(obs, act, z)
            target = model.target(obs, batch.future_next_obs[:, m])
            per_m.append(gaussian_nll(mean, log_var, target.unsqueeze(0).expand_as(mean)))
    assert float(terms["nll"]) == pytest.approx(float(torch.stack(per_m).mean()), rel=1e-5)


def test_study_book_and_paper_presets_use_the_papers_segment():
    for scale in ("book", "study", "paper"):
        assert Config.for_scale(scale).future_length == 5, scale
    assert Config.for_scale("smoke").future_length == 1
    with pytest.raises(ValueError, match="future_length must be >= 1, got 0"):
        Config.for_scale("smoke", future_length=0)
