"""The MI link of the appendix: closed-form Gaussian MI and the classifier estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ria_core.teaching.mi import (
    classifier_mi,
    classifier_mi_details,
    gaussian_mi,
    mi_from_logits,
    sample_correlated_gaussians,
)


def test_gaussian_mi_hand_values():
    assert gaussian_mi(0.0) == 0.0
    assert gaussian_mi(0.5) == pytest.approx(-0.5 * math.log(0.75))
    assert gaussian_mi(0.5) == pytest.approx(0.1438410362)
    assert gaussian_mi(-0.5) == gaussian_mi(0.5)  # MI ignores the sign of the correlation
    assert gaussian_mi(0.8, dim=3) == pytest.approx(3 * gaussian_mi(0.8))  # independent pairs add
    for bad in (1.0, -1.0, 1.5):
        with pytest.raises(ValueError):
            gaussian_mi(bad)
    with pytest.raises(ValueError):
        gaussian_mi(0.3, dim=0)


def test_sample_correlated_gaussians():
    x, y = sample_correlated_gaussians(20_000, 0.6, 3, np.random.default_rng(0))
    assert x.shape == y.shape == (20_000, 3)
    # Standard error of a correlation near 0.6 at n = 20,000 is ~0.005.
    for d in range(3):
        assert np.corrcoef(x[:, d], y[:, d])[0, 1] == pytest.approx(0.6, abs=0.03)
        assert y[:, d].std() == pytest.approx(1.0, abs=0.03)
    assert abs(np.corrcoef(x[:, 0], y[:, 1])[0, 1]) < 0.03
    a = sample_correlated_gaussians(5, 0.6, 2, np.random.default_rng(1))
    b = sample_correlated_gaussians(5, 0.6, 2, np.random.default_rng(1))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_mi_from_logits_prior_correction():
    logits = torch.tensor([0.5, 1.5])
    assert mi_from_logits(logits) == pytest.approx(1.0)
    assert mi_from_logits(logits.numpy(), prior_ratio=4) == pytest.approx(1.0 + math.log(4))


def test_classifier_mi_matches_truth_at_rho_08():
    x, y = sample_correlated_gaussians(4000, 0.8, 1, np.random.default_rng(0))
    res = classifier_mi_details(x, y, seed=0)
    truth = gaussian_mi(0.8)
    assert abs(res.mi - truth) < 0.15
    # The learned density ratio should be close to normalised, and DV agrees with the estimate.
    assert res.ratio_mean == pytest.approx(1.0, abs=0.1)
    assert abs(res.mi_dv - truth) < 0.15
    assert 0.6 < res.heldout_accuracy < 0.8  # the Bayes accuracy at rho = 0.8 is about 0.69


def test_classifier_mi_near_zero_for_independent():
    x, y = sample_correlated_gaussians(4000, 0.0, 1, np.random.default_rng(1))
    assert abs(classifier_mi(x, y, seed=1)) < 0.05


def test_classifier_mi_with_more_negatives():
    # r = 4 negatives per positive: the log(r) prior correction must be applied.
    x, y = sample_correlated_gaussians(3000, 0.8, 1, np.random.default_rng(2))
    est = classifier_mi(x, y, n_neg_ratio=4, epochs=200, seed=2)
    assert abs(est - gaussian_mi(0.8)) < 0.15


def test_concat_head_cannot_see_dependence():
    # The paper's linear head on [x; y] gives an additive logit u(x) + v(y): no MI at all.
    x, y = sample_correlated_gaussians(3000, 0.8, 1, np.random.default_rng(3))
    assert abs(classifier_mi(x, y, head="concat", epochs=200, seed=3)) < 0.08


def test_classifier_mi_is_deterministic_and_leaves_global_state():
    x, y = sample_correlated_gaussians(1000, 0.5, 1, np.random.default_rng(4))
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    e1 = classifier_mi(x, y, epochs=30, seed=5)
    after = torch.rand(1)
    assert torch.equal(before, after)  # global torch RNG untouched
    assert torch.get_num_threads() == threads
    assert classifier_mi(x, y, epochs=30, seed=5) == e1


def test_classifier_mi_input_checks():
    x, y = sample_correlated_gaussians(100, 0.5, 1, np.random.default_rng(0))
    with pytest.raises(ValueError):
        classifier_mi(x, y[:50])
    with pytest.raises(ValueError):
        classifier_mi(x, y, n_neg_ratio=0)
    with pytest.raises(ValueError):
        classifier_mi(x, y, head="nope", epochs=1)
    # 1-D inputs are accepted as [n, 1].
    assert np.isfinite(classifier_mi(x[:, 0], y[:, 0], epochs=2))
