"""Tests of ria_core.method.intervention: the ACDE distance matrix and the similarity weights."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from ria_core.method.intervention import (
    acde,
    acde_grid,
    acde_matrix,
    draw_subset,
    pairwise_l1,
    pairwise_l1_at,
    similarity_weights,
)
from ria_core.method.networks import GaussianEnsemble

FAST = settings(max_examples=15, deadline=None)


pytestmark = pytest.mark.usefixtures("single_thread")


class TinyMeanFn(nn.Module):
    """A nonlinear mean_fn(obs, act, z) -> [N, d] for the tests."""

    def __init__(self, ds: int, da: int, dz: int, d: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(ds + da + dz, 16), nn.Tanh(), nn.Linear(16, d))

    def forward(self, obs: torch.Tensor, act: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, act, z], dim=-1))


def brute_force_acde(mean_fn, obs, act, z) -> torch.Tensor:
    n_states, n_ctx = obs.shape[0], z.shape[0]
    d = torch.zeros(n_ctx, n_ctx, dtype=obs.dtype)
    for j in range(n_ctx):
        for k in range(n_ctx):
            total = 0.0
            for i in range(n_states):
                mu_j = mean_fn(obs[i : i + 1], act[i : i + 1], z[j : j + 1])[0]
                mu_k = mean_fn(obs[i : i + 1], act[i : i + 1], z[k : k + 1])[0]
                total = total + (mu_j - mu_k).abs().mean()
            d[j, k] = total / n_states
    return d


def naive_pairwise_l1(mu: torch.Tensor) -> torch.Tensor:
    # diff[..., i, j, k, :] = mu[..., i, j, :] - mu[..., i, k, :]; materialises [..., S, B, B, d].
    diff = mu.unsqueeze(-2) - mu.unsqueeze(-3)
    return diff.abs().mean(dim=-1).mean(dim=-3)


@FAST
@given(
    n_states=st.integers(1, 4),
    n_ctx=st.integers(1, 4),
    ds=st.integers(1, 3),
    dz=st.integers(1, 3),
    d_out=st.integers(1, 3),
    seed=st.integers(0, 2**16),
)
def test_acde_equals_brute_force(n_states, n_ctx, ds, dz, d_out, seed):
    torch.manual_seed(seed)
    mean_fn = TinyMeanFn(ds, 2, dz, d_out).double()
    obs, act = torch.randn(n_states, ds).double(), torch.randn(n_states, 2).double()
    z = torch.randn(n_ctx, dz).double()
    with torch.no_grad():
        got = acde(mean_fn, obs, act, z)
        expected = brute_force_acde(mean_fn, obs, act, z)
    torch.testing.assert_close(got, expected)


def test_acde_symmetric_zero_diagonal_and_one_call():
    torch.manual_seed(0)
    mean_fn = TinyMeanFn(3, 2, 4, 5)
    calls = []

    def counting_fn(obs, act, z):
        calls.append(obs.shape[0])
        return mean_fn(obs, act, z)

    d = acde(counting_fn, torch.randn(7, 3), torch.randn(7, 2), torch.randn(6, 4))
    assert calls == [7 * 6]
    assert d.shape == (6, 6)
    assert torch.equal(d, d.T)
    assert torch.equal(torch.diagonal(d), torch.zeros(6))
    assert (d >= 0).all()


def test_acde_closed_form_for_mean_linear_in_z():
    torch.manual_seed(1)
    a_mat, b_mat, c_mat = torch.randn(4, 3), torch.randn(4, 5), torch.randn(4, 2)

    def mean_fn(obs, act, z):
        return obs @ a_mat.T + act @ c_mat.T + z @ b_mat.T

    z = torch.randn(6, 5)
    d = acde(mean_fn, torch.randn(9, 3), torch.randn(9, 2), z)
    # The state terms cancel: d[j, k] = mean_dims |B (z_j - z_k)|, whatever the states.
    expected = ((z.unsqueeze(1) - z.unsqueeze(0)) @ b_mat.T).abs().mean(-1)
    torch.testing.assert_close(d, expected, atol=1e-5, rtol=1e-5)


def test_acde_gradient_reaches_z_and_model():
    torch.manual_seed(2)
    mean_fn = TinyMeanFn(3, 1, 2, 4)
    z = torch.randn(5, 2, requires_grad=True)
    acde(mean_fn, torch.randn(6, 3), torch.randn(6, 1), z).sum().backward()
    assert z.grad is not None and z.grad.abs().sum() > 0
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in mean_fn.parameters())


def test_acde_n_states_subset_is_without_replacement_and_reproducible():
    torch.manual_seed(3)
    mean_fn = TinyMeanFn(2, 1, 2, 3)
    obs, act, z = torch.arange(20.0).reshape(10, 2), torch.randn(10, 1), torch.randn(4, 2)
    seen = []

    def recording_fn(o, a, zz):
        seen.append(o)
        return mean_fn(o, a, zz)

    d1 = acde(recording_fn, obs, act, z, n_states=6, generator=torch.Generator().manual_seed(7))
    states_used = seen[0].unique(dim=0)
    assert states_used.shape[0] == 6  # 6 distinct states, each with all 4 contexts
    assert seen[0].shape[0] == 6 * 4
    d2 = acde(mean_fn, obs, act, z, n_states=6, generator=torch.Generator().manual_seed(7))
    torch.testing.assert_close(d1, d2)
    full = acde(mean_fn, obs, act, z)
    torch.testing.assert_close(acde(mean_fn, obs, act, z, n_states=10), full)
    with pytest.raises(ValueError, match=r"n_states must be in \[1, S=10\]"):
        acde(mean_fn, obs, act, z, n_states=11)


def test_acde_n_states_is_unbiased():
    torch.manual_seed(4)
    n_total, n_sub, n_draws = 12, 4, 400
    mean_fn = TinyMeanFn(3, 2, 2, 3)
    obs, act, z = torch.randn(n_total, 3), torch.randn(n_total, 2), torch.randn(5, 2)
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        full = acde(mean_fn, obs, act, z)
        draws = torch.stack(
            [acde(mean_fn, obs, act, z, n_states=n_sub, generator=gen) for _ in range(n_draws)]
        )
        # Per-state contributions c_i[j, k]; full = mean_i c_i.
        per_state = torch.stack(
            [acde(mean_fn, obs[i : i + 1], act[i : i + 1], z) for i in range(n_total)]
        )
    # The mean of n draws without replacement has variance sigma^2 / n * (S - n) / (S - 1)
    # (finite-population correction); the average of n_draws independent estimates divides that
    # by n_draws. Allow 5 standard errors per entry (a deterministic test: the generator is fixed).
    sigma2 = per_state.var(dim=0, correction=0)
    std_err = torch.sqrt(sigma2 / n_sub * (n_total - n_sub) / (n_total - 1) / n_draws)
    err = (draws.mean(0) - full).abs()
    off_diag = ~torch.eye(5, dtype=torch.bool)
    assert (err[off_diag] <= 5 * std_err[off_diag] + 1e-7).all(), (err, std_err)
    # And the subsets do vary (a biased "always the same states" draw would fail above or here).
    assert draws.std(0)[off_diag].min() > 0


def test_acde_shape_errors():
    fn = TinyMeanFn(3, 2, 2, 1)
    with pytest.raises(ValueError, match=r"obs \(4, 3\), act \(5, 2\)"):
        acde(fn, torch.randn(4, 3), torch.randn(5, 2), torch.randn(3, 2))
    with pytest.raises(ValueError, match="mean_fn must return"):
        acde(lambda o, a, z: o.sum(), torch.randn(4, 3), torch.randn(4, 2), torch.randn(3, 2))


@FAST
@given(
    lead=st.sampled_from([(), (2,), (3, 2)]),
    n_states=st.integers(1, 4),
    n_ctx=st.integers(1, 5),
    d_out=st.integers(1, 6),
    seed=st.integers(0, 2**16),
)
def test_pairwise_l1_values_and_gradients_match_naive(lead, n_states, n_ctx, d_out, seed):
    torch.manual_seed(seed)
    mu = torch.randn(*lead, n_states, n_ctx, d_out, dtype=torch.float64, requires_grad=True)
    upstream = torch.randn(*lead, n_ctx, n_ctx, dtype=torch.float64)
    fast = pairwise_l1(mu)
    (grad_fast,) = torch.autograd.grad((fast * upstream).sum(), mu)
    naive = naive_pairwise_l1(mu)
    (grad_naive,) = torch.autograd.grad((naive * upstream).sum(), mu)
    torch.testing.assert_close(fast, naive)
    torch.testing.assert_close(grad_fast, grad_naive)


def test_pairwise_l1_gradcheck():
    torch.manual_seed(5)
    mu = torch.randn(2, 3, 4, 5, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(pairwise_l1, (mu,))


def test_pairwise_l1_with_ensemble_matches_acde_per_member():
    torch.manual_seed(6)
    ds, da, dz, n_members = 3, 2, 2, 3
    model = GaussianEnsemble(ds + da, ds, z_dim=dz, ensemble_size=n_members, hidden_dim=16)
    obs, act, z = torch.randn(5, ds), torch.randn(5, da), torch.randn(4, dz)
    x = torch.cat([obs, act], dim=-1)
    d_members = pairwise_l1(model.pairwise_mean(x.expand(n_members, -1, -1), z.expand(3, -1, -1)))
    assert d_members.shape == (n_members, 4, 4)
    for e in range(n_members):

        def mean_fn(o, a, zz, e=e):
            rows = torch.cat([o, a], dim=-1).expand(n_members, -1, -1)
            return model(rows, zz.expand(n_members, -1, -1))[0][e]

        torch.testing.assert_close(d_members[e], acde(mean_fn, obs, act, z), atol=1e-5, rtol=1e-5)


# -- similarity_weights -------------------------------------------------------------------------


def random_distance_matrix(n: int, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    points = torch.randn(n, 3, generator=gen)
    return torch.cdist(points, points, p=1.0)


@FAST
@given(n=st.integers(2, 12), seed=st.integers(0, 2**16), beta=st.floats(0.05, 5.0))
def test_similarity_weights_range_diagonal_and_monotone(n, seed, beta):
    d = random_distance_matrix(n, seed)
    w = similarity_weights(d, beta=beta)
    assert w.shape == (n, n)
    assert (w > 0).all() and (w <= 1).all()
    torch.testing.assert_close(torch.diagonal(w), torch.ones(n))
    # Larger distance, smaller weight.
    order = torch.argsort(d.flatten())
    assert (w.flatten()[order].diff() <= 1e-6).all()


def test_similarity_weights_hand_example():
    d = torch.tensor([[0.0, 1.0], [1.0, 0.0]])
    # Population std of {0, 1, 1, 0} is 0.5, so d_norm = 1 / 0.5 = 2 off the diagonal.
    expected_off = math.exp(-(1.0 / (0.5 + 1e-6)) / 0.6)
    w = similarity_weights(d)
    torch.testing.assert_close(w, torch.tensor([[1.0, expected_off], [expected_off, 1.0]]))
    # Scale-free: the same matrix in other units gives the same weights (up to the 1e-6).
    torch.testing.assert_close(similarity_weights(100.0 * d), w, atol=1e-5, rtol=1e-5)
    # All distances 0 (e.g. a model that ignores z): every pair fully similar, no NaN.
    torch.testing.assert_close(similarity_weights(torch.zeros(3, 3)), torch.ones(3, 3))


def test_similarity_weights_have_no_grad():
    z = torch.randn(4, 2, requires_grad=True)
    d = torch.cdist(z, z, p=1.0)
    w = similarity_weights(d)
    assert not w.requires_grad and w.grad_fn is None


@pytest.mark.parametrize("beta", [0.0, -1.0, float("nan"), float("inf"), "0.6x", None])
def test_similarity_weights_rejects_bad_beta(beta):
    with pytest.raises(ValueError, match="beta must be a finite number > 0"):
        similarity_weights(torch.zeros(2, 2), beta=beta)


def test_similarity_weights_rejects_non_square():
    with pytest.raises(ValueError, match=r"\[B, B\], got \(2, 3\)"):
        similarity_weights(torch.zeros(2, 3))


def test_similarity_weights_per_matrix_over_leading_dims():
    d = torch.stack([random_distance_matrix(5, 0), 10.0 * random_distance_matrix(5, 1)])
    w = similarity_weights(d)
    torch.testing.assert_close(w[0], similarity_weights(d[0]))
    torch.testing.assert_close(w[1], similarity_weights(d[1]))


def test_pairwise_l1_at_equals_the_full_matrix_at_those_pairs_with_gradients():
    gen = torch.Generator().manual_seed(3)
    mu = torch.randn(2, 7, 5, 3, generator=gen, requires_grad=True)
    rows, cols = torch.tensor([0, 1, 4, 2]), torch.tensor([1, 0, 2, 2])
    full = pairwise_l1(mu)
    some = pairwise_l1_at(mu, rows, cols)
    assert some.shape == (2, 4)
    torch.testing.assert_close(some, full[:, rows, cols])
    assert torch.all(some[:, 3] == 0)  # a pair with itself
    (g_full,) = torch.autograd.grad(full[:, rows, cols].sum(), mu)
    (g_some,) = torch.autograd.grad(pairwise_l1_at(mu, rows, cols).sum(), mu)
    torch.testing.assert_close(g_some, g_full)
    with pytest.raises(ValueError, match="rows and cols"):
        pairwise_l1_at(mu, rows, cols[:2])


# -- acde_matrix: the ACDE the trainer and the analysis use --------------------------------------


def small_dynamics(method: str = "ria_backward", ensemble_size: int = 3):
    """A narrow ContextualDynamics (pendulum sizes) with a backward model for ``ria_backward``."""
    from ria_core.method.config import ModelConfig
    from ria_core.method.dynamics import ContextualDynamics
    from ria_core.method.methods import get_method

    torch.manual_seed(0)
    cfg = ModelConfig(z_dim=2, encoder_hidden=(8,), ensemble_size=ensemble_size, hidden_dim=16)
    return ContextualDynamics(3, 1, cfg, get_method(method))


def member_mean_fn(model, e: int, backward: bool = False):
    """Member e's mean, row by row: the reference form's mean_fn."""

    def mean_fn(obs, act, z):
        if backward:
            x = model.per_member(model.model_input(obs, act))
            return model.backward_model(x, model.per_member(z))[0][e]
        return model(obs, act, z)[0][e]

    return mean_fn


def test_acde_matrix_is_the_member_average_of_the_reference_acde():
    model = small_dynamics()
    obs, act, z = torch.randn(7, 3), torch.randn(7, 1), torch.randn(5, 2)
    with torch.no_grad():
        got = acde_matrix(model, obs, act, z)
        per_member = [acde(member_mean_fn(model, e), obs, act, z) for e in range(3)]
    torch.testing.assert_close(got, torch.stack(per_member).mean(0), atol=1e-6, rtol=1e-5)
    # Averaging the members first (the ensemble-mean ACDE) cancels part of their effects.
    with torch.no_grad():
        assert (acde(model.mean_fn, obs, act, z) <= got + 1e-6).all()


def test_acde_matrix_of_one_member_is_acde_of_the_model_mean():
    model = small_dynamics(ensemble_size=1)
    obs, act, z = torch.randn(6, 3), torch.randn(6, 1), torch.randn(4, 2)
    with torch.no_grad():
        torch.testing.assert_close(
            acde_matrix(model, obs, act, z), acde(model.mean_fn, obs, act, z), atol=1e-6, rtol=1e-5
        )


def test_acde_matrix_draws_the_same_states_as_acde():
    model = small_dynamics(ensemble_size=1)
    obs, act, z = torch.randn(10, 3), torch.randn(10, 1), torch.randn(4, 2)
    with torch.no_grad():
        got = acde_matrix(model, obs, act, z, states=4, generator=torch.Generator().manual_seed(3))
        want = acde(
            model.mean_fn, obs, act, z, n_states=4, generator=torch.Generator().manual_seed(3)
        )
        torch.testing.assert_close(got, want, atol=1e-6, rtol=1e-5)
        # Asking for all the states (or more) draws nothing and uses them in order.
        torch.testing.assert_close(
            acde_matrix(model, obs, act, z, states=10), acde_matrix(model, obs, act, z)
        )
        torch.testing.assert_close(
            acde_matrix(model, obs, act, z, states=99), acde_matrix(model, obs, act, z)
        )


def test_acde_grid_subsets_states_and_members_in_that_order():
    model = small_dynamics()
    obs, act, z = torch.randn(9, 3), torch.randn(9, 1), torch.randn(4, 2)
    gen = torch.Generator().manual_seed(11)
    with torch.no_grad():
        grid = acde_grid(model, obs, act, z, states=5, members=2, generator=gen)
    ref = torch.Generator().manual_seed(11)
    states = torch.randperm(9, generator=ref)[:5]
    members = torch.randperm(3, generator=ref)[:2]
    assert torch.equal(grid.states, states) and torch.equal(grid.members, members)
    assert grid.mean.shape == (2, 5, 4, 3)
    with torch.no_grad():
        want = [acde(member_mean_fn(model, int(e)), obs[states], act[states], z) for e in members]
        torch.testing.assert_close(grid.matrix(), torch.stack(want).mean(0), atol=1e-6, rtol=1e-5)
        # The backward model at the same states and members, from the grid's indices.
        back = acde_grid(
            model, obs, act, z, states=grid.states, members=grid.members, backward=True
        )
        want_back = [
            acde(member_mean_fn(model, int(e), backward=True), obs[states], act[states], z)
            for e in members
        ]
    torch.testing.assert_close(back.matrix(), torch.stack(want_back).mean(0), atol=1e-6, rtol=1e-5)
    rows, cols = torch.tensor([0, 1, 3]), torch.tensor([2, 0, 1])
    torch.testing.assert_close(grid.at(rows, cols), grid.matrix()[rows, cols])


def test_acde_matrix_with_a_numpy_generator_uses_numpy_choice():
    import numpy as np

    model = small_dynamics()
    obs, act, z = torch.randn(20, 3), torch.randn(20, 1), torch.randn(3, 2)
    with torch.no_grad():
        got = acde_matrix(model, obs, act, z, states=6, generator=np.random.default_rng(4))
        idx = torch.as_tensor(np.random.default_rng(4).choice(20, size=6, replace=False))
        torch.testing.assert_close(got, acde_matrix(model, obs[idx], act[idx], z))


def test_acde_matrix_gradients_reach_z():
    model = small_dynamics()
    z = torch.randn(4, 2, requires_grad=True)
    acde_matrix(model, torch.randn(5, 3), torch.randn(5, 1), z).sum().backward()
    assert z.grad is not None and z.grad.abs().sum() > 0


def test_draw_subset_rejects_an_empty_subset():
    with pytest.raises(ValueError, match="at least 1 of the 5 rows, got k=0"):
        draw_subset(5, 0, None, "cpu")
    with pytest.raises(ValueError, match=r"need obs \[S, ds\]"):
        acde_grid(small_dynamics(), torch.randn(5, 3), torch.randn(4, 1), torch.randn(2, 2))
