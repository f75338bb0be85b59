"""Tests of ria_core.method.networks: normaliser, context encoder, ensemble dynamics model,
heads."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from ria_core.method.losses import gaussian_nll
from ria_core.method.networks import (
    PETS_WEIGHT_DECAY,
    ConcatRelationalHead,
    ContextEncoder,
    EnsembleLinear,
    GaussianEnsemble,
    Normalizer,
    SymmetricRelationalHead,
    make_relational_head,
    pets_weight_decay,
)

FAST = settings(max_examples=15, deadline=None)
INJECTIONS = ("input", "late", "none")


pytestmark = pytest.mark.usefixtures("single_thread")


def small_model(z_injection: str = "late", **kw) -> GaussianEnsemble:
    args = dict(in_dim=4, out_dim=3, z_dim=2, ensemble_size=3, hidden_dim=16, n_hidden=3)
    args.update(kw)
    return GaussianEnsemble(z_injection=z_injection, **args)


# -- Normalizer ---------------------------------------------------------------------------------


def test_normalizer_fit_and_round_trip():
    torch.manual_seed(0)
    x = torch.randn(500, 3) * torch.tensor([1.0, 5.0, 0.1]) + torch.tensor([2.0, -1.0, 0.0])
    norm = Normalizer(3).fit(x)
    y = norm(x)
    torch.testing.assert_close(y.mean(0), torch.zeros(3), atol=1e-5, rtol=0)
    torch.testing.assert_close(y.std(0, correction=0), torch.ones(3), atol=1e-5, rtol=0)
    torch.testing.assert_close(norm.denormalize(y), x, atol=1e-5, rtol=1e-5)


def test_normalizer_identity_before_fit_and_state_dict():
    norm = Normalizer(2)
    x = torch.randn(4, 2)
    torch.testing.assert_close(norm.normalize(x), x)
    assert set(norm.state_dict()) == {"mean", "std"}


def test_normalizer_constant_column_gets_unit_std():
    x = torch.stack([torch.randn(100), torch.full((100,), 3.0)], dim=1)
    norm = Normalizer(2).fit(x)
    assert norm.std[1].item() == 1.0
    y = norm(x)
    assert torch.isfinite(y).all()
    torch.testing.assert_close(y[:, 1], torch.zeros(100))


def test_normalizer_any_leading_dims():
    x = torch.randn(5, 7, 3)
    norm = Normalizer(3).fit(x)
    torch.testing.assert_close(norm.mean, x.reshape(-1, 3).mean(0))
    assert norm(x[None]).shape == (1, 5, 7, 3)


def test_normalizer_shape_error():
    with pytest.raises(ValueError, match=r"\[\.\.\., 3\]"):
        Normalizer(3).fit(torch.randn(10, 4))


# -- ContextEncoder -----------------------------------------------------------------------------


@FAST
@given(batch=st.integers(1, 6), k=st.integers(1, 5), feat=st.integers(1, 5), z=st.integers(1, 4))
def test_encoder_shapes(batch, k, feat, z):
    enc = ContextEncoder(feat, history_len=k, hidden_dims=(8, 4), z_dim=z)
    assert enc(torch.randn(batch, k, feat)).shape == (batch, z)
    assert enc(torch.randn(2, batch, k, feat)).shape == (2, batch, z)


def test_encoder_defaults_and_shape_error():
    enc = ContextEncoder(feature_dim=4)
    linears = [m for m in enc.modules() if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [
        (40, 256),
        (256, 128),
        (128, 64),
        (64, 10),
    ]
    with pytest.raises(ValueError, match=r"\(2, 9, 4\)"):
        enc(torch.randn(2, 9, 4))


# -- EnsembleLinear -----------------------------------------------------------------------------


def test_ensemble_linear_matches_per_member_matmul():
    layer = EnsembleLinear(3, 4, 5)
    x = torch.randn(3, 7, 4)
    out = layer(x)
    for e in range(3):
        torch.testing.assert_close(out[e], x[e] @ layer.weight[e] + layer.bias[e])
    assert layer(torch.randn(3, 2, 6, 4)).shape == (3, 2, 6, 5)  # extra middle dims
    with pytest.raises(ValueError, match=r"\[3, \.\.\., 4\]"):
        layer(torch.randn(2, 7, 4))


def test_ensemble_linear_init_truncated_normal():
    layer = EnsembleLinear(4, 100, 50)
    std = 1 / (2 * math.sqrt(100))
    assert layer.weight.abs().max() <= 2 * std + 1e-7
    assert layer.bias.abs().max() == 0
    assert not torch.allclose(layer.weight[0], layer.weight[1])


# -- GaussianEnsemble ---------------------------------------------------------------------------


@FAST
@given(
    injection=st.sampled_from(INJECTIONS),
    n_members=st.integers(1, 3),
    rows=st.integers(1, 5),
    n_hidden=st.integers(1, 3),
    z_dim=st.integers(1, 3),
)
def test_ensemble_shapes(injection, n_members, rows, n_hidden, z_dim):
    model = small_model(injection, ensemble_size=n_members, n_hidden=n_hidden, z_dim=z_dim)
    x = torch.randn(n_members, rows, 4)
    z = torch.randn(n_members, rows, z_dim)
    mean, log_var = model(x, z)
    assert mean.shape == log_var.shape == (n_members, rows, 3)
    assert model.pairwise_mean(x, torch.randn(n_members, 6, z_dim)).shape == (n_members, rows, 6, 3)


def test_ensemble_layer_layout():
    late = small_model("late", n_hidden=4)
    assert [m.in_dim for m in late.hidden_layers] == [4, 16, 16, 18]
    inp = small_model("input", n_hidden=4)
    assert [m.in_dim for m in inp.hidden_layers] == [6, 16, 16, 16]
    none = small_model("none", n_hidden=4)
    assert [m.in_dim for m in none.hidden_layers] == [4, 16, 16, 16]
    assert none.z_dim == 0
    assert small_model("late", z_dim=0).z_injection == "none"
    assert late.output_layer.out_dim == 6


def test_ensemble_z_is_required_and_used():
    model = small_model("late")
    x = torch.randn(3, 5, 4)
    with pytest.raises(ValueError, match="needs z"):
        model(x)
    mean_a, _ = model(x, torch.zeros(3, 5, 2))
    mean_b, _ = model(x, torch.ones(3, 5, 2))
    assert not torch.allclose(mean_a, mean_b)
    # "none" ignores whatever z it gets.
    none = small_model("none")
    torch.testing.assert_close(none(x, torch.randn(3, 5, 2))[0], none(x)[0])


def test_ensemble_bad_arguments():
    with pytest.raises(ValueError, match="'input', 'late', 'none'"):
        small_model("early")
    with pytest.raises(ValueError, match="one value per linear layer"):
        small_model(weight_decay=(1e-4, 1e-4))
    with pytest.raises(ValueError, match=r"got \(3, 5, 5\)"):
        small_model()(torch.randn(3, 5, 5), torch.randn(3, 5, 2))


@FAST
@given(
    injection=st.sampled_from(INJECTIONS),
    n_hidden=st.integers(1, 4),
    n_states=st.integers(1, 5),
    n_ctx=st.integers(1, 5),
    seed=st.integers(0, 2**16),
)
def test_pairwise_mean_equals_forward_on_tiled_inputs(injection, n_hidden, n_states, n_ctx, seed):
    torch.manual_seed(seed)
    model = small_model(injection, n_hidden=n_hidden)
    x = torch.randn(3, n_states, 4)
    z = torch.randn(3, n_ctx, 2)
    x_tiled = x.unsqueeze(2).expand(-1, -1, n_ctx, -1).reshape(3, -1, 4)
    z_tiled = z.unsqueeze(1).expand(-1, n_states, -1, -1).reshape(3, -1, 2)
    expected = model(x_tiled, z_tiled)[0].reshape(3, n_states, n_ctx, 3)
    torch.testing.assert_close(model.pairwise_mean(x, z), expected, atol=1e-5, rtol=1e-5)


def test_pairwise_mean_late_fast_path_has_the_same_gradients():
    torch.manual_seed(0)
    model = small_model("late").double()
    x = torch.randn(3, 4, 4, dtype=torch.float64)
    z = torch.randn(3, 5, 2, dtype=torch.float64, requires_grad=True)
    upstream = torch.randn(3, 4, 5, 3, dtype=torch.float64)
    params = [z, *model.parameters()]
    fast = torch.autograd.grad(
        (model.pairwise_mean(x, z) * upstream).sum(), params, allow_unused=True
    )
    x_tiled = x.unsqueeze(2).expand(-1, -1, 5, -1).reshape(3, -1, 4)
    z_tiled = z.unsqueeze(1).expand(-1, 4, -1, -1).reshape(3, -1, 2)
    slow_mean = model(x_tiled, z_tiled)[0].reshape(3, 4, 5, 3)
    slow = torch.autograd.grad((slow_mean * upstream).sum(), params, allow_unused=True)
    for g_fast, g_slow in zip(fast, slow, strict=True):
        if g_slow is None:  # log-variance bounds: unused by the mean
            assert g_fast is None
        else:
            torch.testing.assert_close(g_fast, g_slow)


def test_log_var_within_bounds_even_for_extreme_raw_outputs():
    model = small_model()
    with torch.no_grad():
        model.output_layer.bias[..., 3:] = torch.tensor([-1e3, 0.0, 1e3])
    _, log_var = model(torch.randn(3, 50, 4), torch.randn(3, 50, 2))
    lo, hi = model.min_log_var, model.max_log_var
    assert (log_var >= lo).all()
    # The second softplus can overshoot max by log(1 + exp(min - max)) ~ 2.8e-5.
    assert (log_var <= lo + nn.functional.softplus(hi - lo)).all()
    torch.testing.assert_close(log_var[..., 0], torch.full((3, 50), -10.0))
    torch.testing.assert_close(log_var[..., 2], torch.full((3, 50), 0.5), atol=1e-4, rtol=0)


def test_log_var_bounds_are_learned():
    model = small_model()
    _, log_var = model(torch.randn(3, 8, 4), torch.randn(3, 8, 2))
    (log_var.sum() + model.regularization()).backward()
    assert model.max_log_var.grad is not None and model.min_log_var.grad is not None
    assert model.max_log_var.shape == model.min_log_var.shape == (3,)


def test_members_are_independent():
    torch.manual_seed(0)
    model = small_model()
    w = model.hidden_layers[0].weight
    assert not torch.allclose(w[0], w[1])
    x = torch.randn(3, 5, 4)
    z = torch.randn(3, 5, 2)
    mean, log_var = model(x, z)
    x2, z2 = x.clone(), z.clone()
    x2[0] += 1.0
    z2[0] -= 1.0
    mean2, log_var2 = model(x2, z2)
    torch.testing.assert_close(mean2[1:], mean[1:])
    torch.testing.assert_close(log_var2[1:], log_var[1:])
    assert not torch.allclose(mean2[0], mean[0])
    # A loss on member 0 alone gives no gradient to the other members' weights.
    model.zero_grad()
    mean[0].sum().backward()
    for layer in [*model.hidden_layers, model.output_layer]:
        assert layer.weight.grad[1:].abs().max() == 0
        assert layer.weight.grad[0].abs().max() > 0


def test_deterministic_under_manual_seed():
    torch.manual_seed(123)
    a = small_model()
    torch.manual_seed(123)
    b = small_model()
    for (name, pa), pb in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert torch.equal(pa, pb), name


def test_regularization_value():
    model = small_model(n_hidden=2, weight_decay=(1.0, 2.0, 3.0))
    layers = [*model.hidden_layers, model.output_layer]
    expected = sum(
        c * 0.5 * (m.weight**2).sum() for c, m in zip((1.0, 2.0, 3.0), layers, strict=True)
    )
    expected = expected + 0.01 * 3 * (0.5 - (-10.0))
    torch.testing.assert_close(model.regularization(), expected)


def test_pets_weight_decay_schedule():
    assert pets_weight_decay(5) == PETS_WEIGHT_DECAY
    assert small_model(n_hidden=4).weight_decay == PETS_WEIGHT_DECAY
    assert pets_weight_decay(2) == (2.5e-5, 1e-4)
    assert pets_weight_decay(3) == (2.5e-5, 5e-5, 1e-4)
    assert small_model(weight_decay=0.0).weight_decay == (0.0,) * 4


def test_short_fit_of_noisy_1d_function_reduces_loss():
    torch.manual_seed(0)
    x = torch.rand(128, 1) * 4 - 2
    y = torch.sin(2 * x) + 0.1 * torch.randn_like(x)
    model = GaussianEnsemble(1, 1, ensemble_size=2, hidden_dim=32, n_hidden=2, z_injection="none")
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    xs = x.expand(2, -1, -1)

    def loss_fn() -> torch.Tensor:
        mean, log_var = model(xs)
        return gaussian_nll(mean, log_var, y) + model.regularization()

    with torch.no_grad():
        initial = loss_fn().item()
    for _ in range(100):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
    with torch.no_grad():
        final = loss_fn().item()
        mse = (model(xs)[0] - y).square().mean().item()
    assert final < initial - 1.0, (initial, final)
    assert mse < 0.1, mse  # the target has variance ~0.5 and noise variance 0.01


# -- Relational heads ---------------------------------------------------------------------------


@FAST
@given(batch=st.integers(1, 7), z_dim=st.integers(1, 5), seed=st.integers(0, 2**16))
def test_concat_head_equals_linear_on_explicit_concatenation(batch, z_dim, seed):
    torch.manual_seed(seed)
    head = ConcatRelationalHead(z_dim)
    z = torch.randn(batch, z_dim)
    pairs = torch.cat(
        [z.unsqueeze(1).expand(-1, batch, -1), z.unsqueeze(0).expand(batch, -1, -1)], dim=-1
    )  # pairs[i, j] = [z_i; z_j]
    expected = head.linear(pairs).squeeze(-1)
    torch.testing.assert_close(head.pairwise_logits(z), expected, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(head(z), expected, atol=1e-5, rtol=1e-5)


def test_concat_head_is_additive():
    head = ConcatRelationalHead(3)
    z = torch.randn(2, 3)
    logits = head.pairwise_logits(z)
    torch.testing.assert_close(logits[0, 0] + logits[1, 1], logits[0, 1] + logits[1, 0])


@FAST
@given(batch=st.integers(1, 7), z_dim=st.integers(1, 5), seed=st.integers(0, 2**16))
def test_symmetric_head_is_symmetric(batch, z_dim, seed):
    torch.manual_seed(seed)
    head = SymmetricRelationalHead(z_dim, proj_dim=3)
    with torch.no_grad():
        head.bias.fill_(0.7)
    z = torch.randn(batch, z_dim)
    logits = head.pairwise_logits(z)
    assert logits.shape == (batch, batch)
    assert torch.equal(logits, logits.T)
    torch.testing.assert_close(torch.diagonal(logits), torch.full((batch,), 0.7))
    explicit = head.logits(
        z.unsqueeze(1).expand(-1, batch, -1), z.unsqueeze(0).expand(batch, -1, -1)
    )
    torch.testing.assert_close(logits, explicit, atol=1e-5, rtol=1e-5)
    assert (logits <= 0.7 + 1e-6).all()


def test_symmetric_head_gradients_finite_at_zero_distance():
    head = SymmetricRelationalHead(4)
    z = torch.randn(3, 4).repeat(2, 1).requires_grad_()  # duplicated contexts: distance 0
    head.pairwise_logits(z).sum().backward()
    assert torch.isfinite(z.grad).all()


def test_make_relational_head():
    assert isinstance(make_relational_head("concat", 5), ConcatRelationalHead)
    head = make_relational_head("symmetric", 5, proj_dim=2)
    assert isinstance(head, SymmetricRelationalHead) and head.proj_dim == 2
    with pytest.raises(ValueError, match="allowed: 'concat', 'symmetric'"):
        make_relational_head("bilinear", 5)
    with pytest.raises(ValueError, match=r"\[B, 5\]"):
        make_relational_head("concat", 5).pairwise_logits(torch.randn(4, 6))


def test_both_ensembles_share_the_bounds_and_the_regulariser():
    from ria_core.method.networks import ProbabilisticEnsemble
    from ria_core.method.networks.multihead import MultiHeadGaussianEnsemble

    single = GaussianEnsemble(4, 3, z_dim=2, ensemble_size=2, hidden_dim=8, n_hidden=2)
    multi = MultiHeadGaussianEnsemble(4, 3, z_dim=2, ensemble_size=2, hidden_dim=8, n_hidden=2)
    assert isinstance(single, ProbabilisticEnsemble) and isinstance(multi, ProbabilisticEnsemble)
    # The module's own parameters, the bounds, come first in parameters() and in checkpoints.
    for model in (single, multi):
        assert list(model.state_dict())[:2] == ["max_log_var", "min_log_var"]
    # One bounding for both: equal bounds, equal log-variances.
    raw = torch.linspace(-30, 30, 21).unsqueeze(-1).expand(-1, 3)
    torch.testing.assert_close(single.bound_log_var(raw), multi.bound_log_var(raw))
    # The multi-head regulariser: each path's coefficient on every head's copy of its layer.
    decay = multi.weight_decay
    layers = [*multi.trunk, multi.head_hidden, multi.head_output]
    pairs = zip(decay, layers, strict=True)
    expected = sum(c * 0.5 * layer.weight.square().sum() for c, layer in pairs)
    expected = expected + 0.01 * 3 * (0.5 - (-10.0))
    torch.testing.assert_close(multi.regularization(), expected)
    with pytest.raises(ValueError, match="need min_log_var < max_log_var"):
        MultiHeadGaussianEnsemble(4, 3, max_log_var=-1.0, min_log_var=0.0)
