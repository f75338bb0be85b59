"""ria_core.analysis.relation_base_rate: the loss of a head that ignores the contexts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ria_core.analysis.relation_base_rate import (
    binary_entropy,
    relation_base_rates,
    relation_targets,
)
from ria_core.experiment.training import train
from ria_core.method.config import Config
from ria_core.method.losses import relation_loss
from ria_core.method.methods import get_method


def test_binary_entropy():
    assert binary_entropy(0.5) == pytest.approx(math.log(2))
    assert binary_entropy(0.0) == 0.0 and binary_entropy(1.0) == 0.0
    p = 7 / 127  # the book's batch: 8 samples from each of 16 trajectories
    assert binary_entropy(p) == pytest.approx(-p * math.log(p) - (1 - p) * math.log(1 - p))
    assert binary_entropy(p) == pytest.approx(0.2133, abs=1e-4)
    assert np.allclose(binary_entropy(np.array([0.1, 0.9])), binary_entropy(0.1))


def test_the_base_rate_is_the_loss_of_the_best_constant_head():
    # A batch of 4 trajectories x 3 samples: the constant logit of the share of positives
    # scores H(share) under eq. 2, and any other constant scores more.
    traj = torch.arange(4).repeat_interleave(3)
    same = traj[:, None] == traj[None, :]
    share = 2 / 11
    at = float(relation_loss(torch.full((12, 12), math.log(share / (1 - share))), same))
    assert at == pytest.approx(binary_entropy(share), rel=1e-6)
    assert float(relation_loss(torch.zeros(12, 12), same)) > at


@pytest.fixture(scope="module")
def short_runs():
    # 2 episodes per iteration for batches of 4 trajectories: iteration 0 must repeat them.
    base = dict(episodes_per_iteration=2, iterations=2, epochs_per_iteration=1, collect="random")
    return {
        m: train(Config.for_scale("smoke", method=m, **base), progress=False)
        for m in ("no_intervention", "ria")
    }


def test_eq2_base_rates_per_iteration(short_runs):
    result = short_runs["no_intervention"]
    cfg = result.config
    table = relation_base_rates(result, n_batches=200)
    assert list(table.index) == [0, 1]
    assert list(table["trajectories"]) == [2, 4]
    share = (cfg.segments_per_trajectory - 1) / (cfg.batch_size - 1)
    # Iteration 1 draws 4 distinct trajectories: exactly the share of Exercise 1.
    assert table.loc[1, "mean target"] == pytest.approx(share, abs=1e-6)
    # Iteration 0 has 2 trajectories for 4 slots: each batch repeats them, so more positives.
    # With replacement, a sample's other slots of its trajectory: 7 + 8 * (3 / 2) expected.
    expected = (cfg.segments_per_trajectory - 1 + cfg.segments_per_trajectory * 3 / 2) / (
        cfg.batch_size - 1
    )
    assert table.loc[0, "mean target"] == pytest.approx(expected, abs=0.03)
    assert (table["base-rate loss"] == binary_entropy(table["mean target"].to_numpy())).all()
    assert (table["least loss"] == 0).all()


def test_eq6_targets_are_soft_and_their_least_loss_is_positive(short_runs):
    result = short_runs["ria"]
    table = relation_base_rates(result, n_model_batches=10)
    share = (result.config.segments_per_trajectory - 1) / (result.config.batch_size - 1)
    assert table.loc[1, "mean target"] > share  # the soft targets w of the other pairs
    assert (table["least loss"] > 0).all()
    assert (table["least loss"] < table["base-rate loss"]).all()


def test_methods_without_a_relation_loss_are_refused():
    with pytest.raises(ValueError, match="no relation loss"):
        relation_base_rates(
            train(Config.for_scale("smoke", method="pets", iterations=1), progress=False)
        )
    result = train(Config.for_scale("smoke", method="cadm", iterations=1), progress=False)
    with pytest.raises(ValueError, match="no relation loss"):
        relation_targets(result.model, None, get_method("cadm"), result.config)
