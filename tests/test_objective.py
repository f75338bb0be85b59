"""Tests of ria_core.method.objective: the paper's loss terms one by one, and their weighted sum."""

from __future__ import annotations

import pytest
import torch

from ria_core.method.config import Config, ModelConfig
from ria_core.method.data import Batch
from ria_core.method.factory import build_dynamics
from ria_core.method.intervention import ACDEGrid
from ria_core.method.methods import get_method
from ria_core.method.objective import (
    compute_losses,
    dist_term,
    future_rows,
    loss_weights,
    prediction_term,
    relation_term,
)
from ria_core.method.tmcl import tmcl_loss

pytestmark = pytest.mark.usefixtures("single_thread")


def hand_batch(traj: list[int], env_id: list[int], seed: int = 0) -> Batch:
    """B pendulum-sized samples (ds = 3, da = 1, k = 2) with the given trajectory and setting."""
    g = torch.Generator().manual_seed(seed)
    n = len(traj)
    return Batch(
        obs=torch.randn(n, 3, generator=g),
        act=torch.randn(n, 1, generator=g),
        next_obs=torch.randn(n, 3, generator=g),
        history=torch.randn(n, 2, 7, generator=g),
        traj=torch.tensor(traj),
        env_id=torch.tensor(env_id),
    )


def small_model(method: str):
    torch.manual_seed(0)
    cfg = ModelConfig(history_len=2, z_dim=2, encoder_hidden=(8,), ensemble_size=2, hidden_dim=8)
    return build_dynamics(3, 1, cfg, get_method(method))


def test_dist_term_averages_the_acde_over_the_pairs_that_should_match():
    # One state, one member, one output dim: the ACDE of contexts j, k is |mu_j - mu_k|.
    grid = ACDEGrid(mean=torch.tensor([0.0, 1.0, 3.0]).view(1, 1, 3, 1), states=None, members=None)
    batch = hand_batch(traj=[0, 0, 1], env_id=[0, 1, 1])
    # Same trajectory: the pair (0, 1), |0 - 1| = 1; same setting: (1, 2), |1 - 3| = 2.
    assert float(dist_term(grid, batch, get_method("ria"))) == pytest.approx(1.0)
    assert float(dist_term(grid, batch, get_method("true_label"))) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="has no dist loss"):
        dist_term(grid, batch, get_method("ria_no_dist"))


def test_the_total_is_the_weighted_sum_of_the_terms():
    model = small_model("ria_backward")
    batch = hand_batch(traj=[0, 0, 1, 1, 2, 2], env_id=[0, 0, 1, 1, 0, 0])
    config = Config.for_scale("smoke", method="ria_backward", relation_weight=0.3, dist_weight=2.0)
    terms = compute_losses(model, batch, get_method("ria_backward"), config)
    assert set(terms) == {"nll", "reg", "relation", "dist", "backward", "total", "acde_all"}
    expected = (
        terms["nll"]
        + terms["reg"]
        + 0.3 * terms["relation"]
        + 2.0 * terms["dist"]
        + 0.5 * terms["backward"]
    )
    torch.testing.assert_close(terms["total"], expected)
    assert loss_weights(config)["backward"] == 0.5
    # acde_all is a diagnostic: positive, and not in the total.
    assert float(terms["acde_all"]) > 0


def test_a_method_gets_only_its_terms():
    batch = hand_batch(traj=[0, 0, 1, 1], env_id=[0, 0, 1, 1])
    for method, present in [
        ("pets", {"nll", "reg"}),
        ("no_intervention", {"nll", "reg", "relation"}),
        ("cadm", {"nll", "reg", "backward"}),
        ("tmcl", {"nll", "reg"}),
    ]:
        config = Config.for_scale("smoke", method=method)
        terms = compute_losses(small_model(method), batch, get_method(method), config)
        assert set(terms) == present | {"total"}, method


def test_relation_term_for_the_intervention_needs_the_acde():
    model = small_model("ria")
    batch = hand_batch(traj=[0, 0, 1, 1], env_id=[0, 0, 1, 1])
    z = model.encode(batch.history)
    with pytest.raises(ValueError, match="needs the ACDE d, got None"):
        relation_term(model, z, batch, get_method("ria"))
    # With d = 0 everywhere every pair is a full positive (w = 1): the relation loss of eq. 6
    # is then eq. 2 with every pair labelled "same".
    all_same = hand_batch(traj=[0, 0, 0, 0], env_id=[0, 0, 0, 0])
    d0 = torch.zeros(4, 4)
    torch.testing.assert_close(
        relation_term(model, z, batch, get_method("ria"), d0),
        relation_term(model, z, all_same, get_method("no_intervention")),
    )


@pytest.mark.parametrize("warmup", [False, True])
def test_tmcl_prediction_term_is_multiple_choice_over_trajectories(warmup):
    model = small_model("tmcl")
    batch = hand_batch(traj=[3, 3, 5, 5], env_id=[0, 0, 1, 1])
    z = model.encode(batch.history)
    rows = future_rows(model, batch, z)
    assert rows.segments.tolist() == [3, 3, 5, 5]
    mean_all, log_var_all = model.forward_all(rows.obs, rows.act, rows.z)
    want, _ = tmcl_loss(mean_all, log_var_all, rows.target, batch.traj, warmup)
    torch.testing.assert_close(prediction_term(model, rows, get_method("tmcl"), warmup), want)
