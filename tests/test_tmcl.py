"""Tests of the TMCL baseline's parts: the multi-head ensemble and the multiple-choice losses."""

from __future__ import annotations

import pytest
import torch

from ria_core.method.losses import gaussian_nll
from ria_core.method.networks.multihead import MEAN_HEAD, MultiHeadGaussianEnsemble, mixture_moments
from ria_core.method.tmcl import (
    assign_heads,
    choose_head,
    head_errors,
    no_adaptation_heads,
    recent_transitions,
    row_head_losses,
    segment_head_losses,
    select_heads,
    tmcl_loss,
)

E, H = 2, 2


pytestmark = pytest.mark.usefixtures("single_thread")


def small_model(**kw) -> MultiHeadGaussianEnsemble:
    args = dict(in_dim=4, out_dim=3, z_dim=2, n_heads=3, ensemble_size=2, hidden_dim=16)
    args.update(kw)
    return MultiHeadGaussianEnsemble(n_hidden=3, **args)


# -- the two-regime problem: y = 2x (regime 0) or y = -2x (regime 1), z = 0 -------------------


def two_regime_batch(
    g: torch.Generator, n_segments: int = 8, per_segment: int = 10
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """x, y ``[N, 1]``, segment ids ``[N]`` and each segment's regime ``[S]`` (alternating)."""
    regime = torch.arange(n_segments) % 2
    x = torch.rand(n_segments, per_segment, 1, generator=g) * 2 - 1
    y = torch.where(regime.view(-1, 1, 1) == 0, 2 * x, -2 * x)
    segment_ids = torch.arange(n_segments).repeat_interleave(per_segment)
    return x.reshape(-1, 1), y.reshape(-1, 1), segment_ids, regime


def zero_context(model: MultiHeadGaussianEnsemble, n: int) -> torch.Tensor:
    return torch.zeros(model.ensemble_size, n, model.z_dim)


def predictor(model: MultiHeadGaussianEnsemble):
    """A HeadPredictor for the 1-D problem: obs is x, next_obs is y, act is unused."""

    def predict_all(obs, act, next_obs, z):
        x = obs.unsqueeze(0).expand(model.ensemble_size, -1, -1)
        z_rows = z.unsqueeze(0).expand(model.ensemble_size, -1, -1)
        mean_all, _ = model.forward_all(x, z_rows)
        return mean_all, next_obs

    return predict_all


@pytest.fixture(scope="module")
def trained() -> MultiHeadGaussianEnsemble:
    """A tiny model after a short warm-up and winner-take-all training (about 0.5 s)."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    # The default depth (a 3-layer trunk + one hidden layer per head), only narrow.
    model = MultiHeadGaussianEnsemble(1, 1, z_dim=1, n_heads=H, ensemble_size=E, hidden_dim=32)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for step in range(210):
        x, y, segment_ids, _ = two_regime_batch(g)
        mean_all, log_var_all = model.forward_all(x.expand(E, -1, -1), zero_context(model, len(x)))
        loss, _ = tmcl_loss(mean_all, log_var_all, y, segment_ids, warmup=step < 10)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval()


def test_heads_specialise_to_the_two_regimes(trained):
    x, y, segment_ids, regime = two_regime_batch(torch.Generator().manual_seed(1), n_segments=20)
    with torch.no_grad():
        mean_all, log_var_all = trained.forward_all(
            x.expand(E, -1, -1), zero_context(trained, len(x))
        )
    assignment = assign_heads(segment_head_losses(mean_all, log_var_all, y, segment_ids))
    head_a, head_b = assignment[regime == 0], assignment[regime == 1]
    assert (head_a == head_a[0]).all() and (head_b == head_b[0]).all()
    assert head_a[0] != head_b[0]
    # The winners really fit their regime (not just "less badly"): y has variance 4/3 here.
    for r, head in ((0, head_a[0]), (1, head_b[0])):
        rows = regime.repeat_interleave(10) == r
        err = (mean_all[:, head, rows] - y[rows]).square().mean()
        other = (mean_all[:, 1 - head, rows] - y[rows]).square().mean()
        assert err < 0.3 and err < 0.1 * other


def test_choose_head_picks_each_regimes_head(trained):
    g = torch.Generator().manual_seed(2)
    x, y, segment_ids, regime = two_regime_batch(g, n_segments=4, per_segment=9)
    with torch.no_grad():
        mean_all, log_var_all = trained.forward_all(
            x.expand(E, -1, -1), zero_context(trained, len(x))
        )
    expected = assign_heads(segment_head_losses(mean_all, log_var_all, y, segment_ids))
    assert expected[regime == 0].unique().numel() == 1 and expected[0] != expected[1]

    obs, next_obs = x.reshape(4, 9, 1), y.reshape(4, 9, 1)
    act = torch.zeros(4, 9, 1)
    z = torch.zeros(4, 1)
    chosen = choose_head(predictor(trained), obs, act, next_obs, z)
    assert chosen.dtype == torch.long and chosen.tolist() == expected.tolist()

    # Only two valid transitions in episode 0, none in episode 3 (its first step).
    valid = torch.ones(4, 9, dtype=torch.bool)
    valid[0, :7] = False
    valid[3] = False
    chosen = choose_head(predictor(trained), obs, act, next_obs, z, valid)
    assert chosen.tolist()[:3] == expected.tolist()[:3] and chosen[3] == MEAN_HEAD
    errors = head_errors(predictor(trained), obs, act, next_obs, z, valid)
    assert errors.shape == (H, 4) and errors[:, 3].isnan().all()
    torch.testing.assert_close(
        errors[:, 0],
        head_errors(predictor(trained), obs[:1, 7:], act[:1, 7:], next_obs[:1, 7:], z[:1])[:, 0],
    )


def test_select_heads_from_the_planners_history(trained):
    g = torch.Generator().manual_seed(3)
    x, y, segment_ids, regime = two_regime_batch(g, n_segments=2, per_segment=10)
    with torch.no_grad():
        mean_all, log_var_all = trained.forward_all(
            x.expand(E, -1, -1), zero_context(trained, len(x))
        )
    expected = assign_heads(segment_head_losses(mean_all, log_var_all, y, segment_ids))
    # History rows [obs, act, next_obs] with ds = da = 1; keep x away from 0 so no real row is
    # all zero. Episode 0: 10 real rows; episode 1: 4 real rows after 6 padding rows.
    x = x.sign() * (x.abs() + 0.1)
    y = torch.where(regime.repeat_interleave(10).view(-1, 1) == 0, 2 * x, -2 * x)
    history = torch.cat([x, torch.full_like(x, 0.5), y], dim=-1).reshape(2, 10, 3)
    history[1, :6] = 0.0
    obs, act, next_obs, valid = recent_transitions(history, 1, 1)
    assert obs.shape == (2, 9, 1) and valid[0].all() and valid[1].sum() == 4
    torch.testing.assert_close(act, torch.full((2, 9, 1), 0.5) * valid[..., None])
    z = torch.zeros(2, 1)
    heads = select_heads(predictor(trained), history, 1, 1, z, adapt=True)
    assert heads.tolist() == expected.tolist()
    empty = torch.zeros(2, 10, 3)
    assert select_heads(predictor(trained), empty, 1, 1, z, adapt=True).tolist() == [-1, -1]
    assert select_heads(predictor(trained), history, 1, 1, z, adapt=False).tolist() == [-1, -1]
    assert no_adaptation_heads(3).tolist() == [MEAN_HEAD] * 3


# -- the model -----------------------------------------------------------------------------------


def test_forward_all_and_forward_shapes_and_head_selection():
    torch.manual_seed(0)
    model = small_model()
    x, z = torch.randn(2, 7, 4), torch.randn(2, 7, 2)
    mean_all, log_var_all = model.forward_all(x, z)
    assert mean_all.shape == log_var_all.shape == (2, 3, 7, 3)
    assert (log_var_all > model.min_log_var).all() and (log_var_all < 0.5 + 1e-4).all()
    for h in range(3):
        mean, log_var = model(x, z, head=h)
        assert mean.shape == (2, 7, 3)
        torch.testing.assert_close(mean, mean_all[:, h])
        torch.testing.assert_close(log_var, log_var_all[:, h])
    head = torch.tensor([0, 1, 2, -1, 2, 0, -1])
    mean, log_var = model(x, z, head=head)
    mix_mean, mix_log_var = model(x, z)
    for i, h in enumerate(head.tolist()):
        want_mean = mix_mean[:, i] if h == MEAN_HEAD else mean_all[:, h, i]
        want_log_var = mix_log_var[:, i] if h == MEAN_HEAD else log_var_all[:, h, i]
        torch.testing.assert_close(mean[:, i], want_mean)
        torch.testing.assert_close(log_var[:, i], want_log_var)
    # The heads differ (their own weights), and z reaches them.
    assert not torch.allclose(mean_all[:, 0], mean_all[:, 1])
    assert not torch.allclose(model.forward_all(x, z + 1.0)[0], mean_all)
    with pytest.raises(ValueError):
        model(x, z, head=3)
    with pytest.raises(ValueError):
        model(x, z, head=torch.tensor([3] * 7))
    with pytest.raises(ValueError):
        model.forward_all(x, None)


def test_mean_over_heads_is_the_moment_matched_mixture():
    torch.manual_seed(0)
    mean_all, log_var_all = torch.randn(2, 3, 5, 4), torch.randn(2, 3, 5, 4)
    mean, log_var = mixture_moments(mean_all, log_var_all)
    torch.testing.assert_close(mean, mean_all.mean(dim=1))
    # E[var] + Var[mean], the variance of the equal-weight mixture, checked by sampling.
    draws = mean_all + log_var_all.mul(0.5).exp() * torch.randn(50_000, 2, 3, 5, 4)
    sample_var = draws.transpose(1, 2).reshape(-1, 2, 5, 4).var(dim=0)  # pool draws and heads
    torch.testing.assert_close(log_var.exp(), sample_var, rtol=0.05, atol=0.0)


def test_no_trunk_regularization_and_no_context():
    model = MultiHeadGaussianEnsemble(3, 2, z_dim=0, n_heads=2, ensemble_size=2, n_hidden=1)
    assert len(model.trunk) == 0 and model.weight_decay == (2.5e-5, 1e-4)
    mean_all, _ = model.forward_all(torch.randn(2, 5, 3))
    assert mean_all.shape == (2, 2, 5, 2)
    model = small_model()
    reg = model.regularization()
    assert reg.dim() == 0 and reg > 0
    reg.backward()
    assert model.head_hidden.weight.grad is not None and model.trunk[0].weight.grad is not None
    with pytest.raises(ValueError):
        small_model(weight_decay=(1e-4, 1e-4))


# -- the losses ----------------------------------------------------------------------------------


def test_assign_heads_on_a_hand_matrix():
    losses = torch.tensor([[1.0, 5.0, 0.2, 3.0], [2.0, 1.0, 0.3, 3.0], [0.5, 4.0, 9.0, 3.0]])
    assert assign_heads(losses).tolist() == [2, 1, 0, 0]  # a tie goes to the lowest head


def test_segment_losses_match_gaussian_nll_per_head_and_segment():
    torch.manual_seed(0)
    mean_all, log_var_all = torch.randn(2, 3, 12, 4), torch.randn(2, 3, 12, 4)
    target = torch.randn(12, 4)
    segment_ids = torch.tensor([7, 7, 7, 2, 2, 2, 2, 9, 9, 9, 9, 9])  # any ids, any sizes
    losses = segment_head_losses(mean_all, log_var_all, target, segment_ids)
    assert losses.shape == (3, 3)
    for k, sid in enumerate([2, 7, 9]):  # torch.unique order
        rows = segment_ids == sid
        for h in range(3):
            want = gaussian_nll(mean_all[:, h, rows], log_var_all[:, h, rows], target[rows])
            torch.testing.assert_close(losses[h, k], want)
    # A target per member gives the same when all members share it.
    torch.testing.assert_close(
        row_head_losses(mean_all, log_var_all, target.expand(2, -1, -1)),
        row_head_losses(mean_all, log_var_all, target),
    )


def test_warmup_loss_is_the_mean_over_heads():
    torch.manual_seed(0)
    mean_all, log_var_all = torch.randn(2, 3, 12, 4), torch.randn(2, 3, 12, 4)
    target, segment_ids = torch.randn(12, 4), torch.arange(4).repeat_interleave(3)
    loss, assignment = tmcl_loss(mean_all, log_var_all, target, segment_ids, warmup=True)
    want = torch.stack(
        [gaussian_nll(mean_all[:, h], log_var_all[:, h], target) for h in range(3)]
    ).mean()
    torch.testing.assert_close(loss, want)
    losses = segment_head_losses(mean_all, log_var_all, target, segment_ids)
    assert assignment.tolist() == assign_heads(losses).tolist()
    # After warm-up: the mean over segments of the winner's loss (equal-sized segments).
    loss, _ = tmcl_loss(mean_all, log_var_all, target, segment_ids, warmup=False)
    torch.testing.assert_close(loss, losses.min(dim=0).values.mean())


def test_winner_take_all_sends_no_gradient_to_a_head_that_wins_nothing():
    torch.manual_seed(0)
    model = small_model(n_heads=2)
    # Make head 1 (of both members) clearly worse, so head 0 wins every segment.
    with torch.no_grad():
        model.head_output.bias.view(2, 2, -1)[:, 1, :3] += 50.0  # the means of slice e*H + 1
    x, z = torch.randn(2, 20, 4), torch.randn(2, 20, 2)
    target, segment_ids = torch.zeros(20, 3), torch.arange(4).repeat_interleave(5)
    mean_all, log_var_all = model.forward_all(x, z)
    loss, assignment = tmcl_loss(mean_all, log_var_all, target, segment_ids, warmup=False)
    assert assignment.tolist() == [0, 0, 0, 0]
    loss.backward()
    for layer in (model.head_hidden, model.head_output):
        grad = layer.weight.grad.view(2, 2, *layer.weight.shape[1:])  # [E, H, in, out]
        assert (grad[:, 1] == 0).all()
        assert grad[:, 0].abs().sum() > 0
        assert (layer.bias.grad.view(2, 2, -1)[:, 1] == 0).all()
    assert model.trunk[0].weight.grad.abs().sum() > 0
    # During warm-up the same batch trains both heads.
    model.zero_grad()
    mean_all, log_var_all = model.forward_all(x, z)
    tmcl_loss(mean_all, log_var_all, target, segment_ids, warmup=True)[0].backward()
    weight = model.head_hidden.weight
    assert weight.grad.view(2, 2, *weight.shape[1:])[:, 1].abs().sum() > 0


def test_bad_shapes_are_rejected():
    mean_all = torch.zeros(2, 3, 4, 5)
    with pytest.raises(ValueError):
        tmcl_loss(mean_all, mean_all, torch.zeros(3, 5), torch.zeros(4, dtype=torch.long), True)
    with pytest.raises(ValueError):
        tmcl_loss(mean_all, mean_all, torch.zeros(4, 5), torch.zeros(4), True)  # float ids
    with pytest.raises(ValueError):
        assign_heads(torch.zeros(3))
    with pytest.raises(ValueError):
        recent_transitions(torch.zeros(2, 10, 4), 1, 1)


# -- TMCLDynamics: the TMCL model behind the DynamicsModel contract ------------------------------


def tmcl_dynamics(method: str = "tmcl"):
    from ria_core.method.config import ModelConfig
    from ria_core.method.factory import build_dynamics
    from ria_core.method.methods import get_method

    torch.manual_seed(0)
    cfg = ModelConfig(history_len=4, z_dim=2, encoder_hidden=(8,), ensemble_size=2, hidden_dim=8)
    return build_dynamics(3, 1, cfg, get_method(method)).eval()


def test_tmcl_plans_with_its_chosen_head_in_a_planning_context():
    from ria_core.method.tmcl import HeadContext
    from ria_core.planning import map_context

    model = tmcl_dynamics()
    g = torch.Generator().manual_seed(0)
    history = torch.randn(3, 4, 7, generator=g)
    history[2] = 0.0  # an episode at its first step: nothing to adapt on
    with torch.no_grad():
        context = model.planning_context(history)
        assert isinstance(context, HeadContext)
        z = model.encode(history)
        torch.testing.assert_close(context.z, z)
        want = select_heads(model.head_predictor, history, 3, 1, z, adapt=True)
        assert context.head.dtype == torch.long and torch.equal(context.head, want)
        assert context.head[2] == MEAN_HEAD

        # What the planner sees per row: each episode's prediction with its own head.
        obs, act = torch.randn(3, 3, generator=g), torch.randn(3, 1, generator=g)
        rows = map_context(context, model.per_member)
        assert rows.z.shape == (2, 3, 2) and rows.head.shape == (2, 3)
        got = model.predict_next_obs(model.per_member(obs), model.per_member(act), rows)
        for i in range(3):
            head = int(context.head[i])
            mean, _ = model(
                obs[i : i + 1], act[i : i + 1], z[i : i + 1], None if head < 0 else head
            )
            expected = obs[i] + model.out_norm.denormalize(mean[:, 0])
            torch.testing.assert_close(got[:, i], expected)
        with pytest.raises(TypeError, match="plans with a HeadContext"):
            model.predict_next_obs(model.per_member(obs), model.per_member(act), rows.z)


def test_tmcl_without_adaptation_plans_with_the_mean_over_heads():
    model = tmcl_dynamics("tmcl_no_adapt")
    with torch.no_grad():
        context = model.planning_context(torch.randn(4, 4, 7))
    assert context.head.tolist() == [MEAN_HEAD] * 4


def test_mpc_chunks_a_planning_context_like_z():
    import numpy as np

    from ria_core.envs import get_family
    from ria_core.planning import CEMConfig, PlannerConfig, model_agent

    model = tmcl_dynamics()
    spec = get_family("pendulum")
    low, high = spec.action_bounds()
    g = torch.Generator().manual_seed(1)
    obs, cand = torch.randn(5, 3, generator=g), torch.rand(5, 4, 3, 1, generator=g) * 4 - 2
    with torch.no_grad():
        context = model.planning_context(torch.randn(5, 4, 7, generator=g))
        returns = {}
        for max_rows in (None, 8):  # 8 rows: two environments per chunk
            cfg = PlannerConfig(
                horizon=3, cem=CEMConfig(population=4, elites=2), particles=2, max_rows=max_rows
            )
            agent = model_agent(model, spec.reward_fn, np.asarray(low), np.asarray(high), cfg)
            returns[max_rows] = agent.score.returns(obs, context, cand)
    torch.testing.assert_close(returns[8], returns[None])


def test_each_method_gets_its_model_class_and_loads_back_as_it(tmp_path):
    from ria_core.files import DamagedRunError
    from ria_core.method.dynamics import ContextualDynamics
    from ria_core.method.factory import load_model
    from ria_core.method.methods import get_method
    from ria_core.method.tmcl import TMCLDynamics

    tmcl = tmcl_dynamics()
    assert type(tmcl) is TMCLDynamics
    # Both classes keep the contract; a planning-only model (the true pendulum) does not.
    from ria_core.method.dynamics import DynamicsModel
    from ria_core.method.factory import build_dynamics
    from ria_core.planning import PlanningModel, TruePendulumModel

    single = build_dynamics(3, 1, tmcl.cfg, get_method("ria"))
    assert type(single) is ContextualDynamics
    assert isinstance(tmcl, DynamicsModel) and isinstance(single, DynamicsModel)
    oracle = TruePendulumModel()
    assert isinstance(oracle, PlanningModel) and not isinstance(oracle, DynamicsModel)
    tmcl.save(tmp_path / "model.pt")
    again = load_model(tmp_path / "model.pt")
    assert type(again) is TMCLDynamics
    for key, value in tmcl.state_dict().items():
        assert torch.equal(again.state_dict()[key], value), key
    with pytest.raises(DamagedRunError, match="has 3 prediction heads"):
        ContextualDynamics.load(tmp_path / "model.pt")
    with pytest.raises(ValueError, match="needs a method with >= 2 heads"):
        TMCLDynamics(3, 1, tmcl.cfg, get_method("ria"))
