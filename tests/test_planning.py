"""CEM, the MPC agent's particle bookkeeping, the true-physics pendulum, and a swing-up."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from ria_core.envs import get_family, make
from ria_core.method.rollout import collect
from ria_core.planning import (
    CEMConfig,
    CEMOptimizer,
    MPCAgent,
    PlannerConfig,
    PlanningModel,
    Scorer,
    TruePendulumModel,
    model_agent,
)

# -- CEM ----------------------------------------------------------------------------------------


def _quadratic(opt: torch.Tensor):
    """Objective with maximum 0 at ``opt [n, *shape]``, for candidates ``[n, P, *shape]``."""

    def objective(cand: torch.Tensor) -> torch.Tensor:
        return -((cand - opt.unsqueeze(1)) ** 2).flatten(2).sum(-1)

    return objective


def test_cem_finds_batched_quadratic_optima():
    gen = torch.Generator().manual_seed(0)
    lower, upper = -torch.ones(4, 2), torch.ones(4, 2)
    # Six problems with different optima, all inside the box.
    opt = torch.rand(6, 4, 2, generator=gen) * 1.6 - 0.8
    cem = CEMOptimizer(CEMConfig(population=300, elites=30, iterations=15), lower, upper, gen)
    sol = cem.optimize(_quadratic(opt), torch.zeros(6, 4, 2))
    assert sol.shape == (6, 4, 2)
    assert (sol - opt).abs().max() < 0.05


@pytest.mark.parametrize("sampling", ["pets", "clip"])
def test_cem_respects_bounds_and_lands_on_them(sampling):
    gen = torch.Generator().manual_seed(1)
    lower, upper = torch.tensor([-1.0]), torch.tensor([2.0])
    # Optima above, below, inside, and inside next to the upper bound.
    opt = torch.tensor([[5.0], [-5.0], [0.5], [1.9]])
    seen = []

    def objective(cand: torch.Tensor) -> torch.Tensor:
        seen.append(cand.clone())
        return _quadratic(opt)(cand)

    cfg = CEMConfig(population=200, elites=20, iterations=10, sampling=sampling)
    cem = CEMOptimizer(cfg, lower, upper, gen)
    sol = cem.optimize(objective, cem.middle.expand(4, 1))
    cand = torch.cat(seen, dim=1)
    assert (cand >= lower).all() and (cand <= upper).all()
    assert (sol >= lower).all() and (sol <= upper).all()
    # CEM's variance shrinks as it converges, so it stops a little short of a bound optimum
    # (worst of 50 seeds: 1.5 % of the width with these settings).
    err = (sol - opt.clamp(lower, upper)).abs() / (upper - lower)
    assert err.max() < 0.03


def test_cem_bounds_hold_in_several_dims():
    lower = torch.tensor([[-2.0, 0.0], [-1.0, 0.5]])
    upper = torch.tensor([[2.0, 1.0], [3.0, 0.6]])
    opt = torch.stack([upper + 5.0, lower - 5.0, (lower + upper) / 2])
    for sampling in ("pets", "clip"):
        seen: list[torch.Tensor] = []

        def objective(cand: torch.Tensor, seen: list[torch.Tensor] = seen) -> torch.Tensor:
            seen.append(cand.clone())
            return _quadratic(opt)(cand)

        cem = CEMOptimizer(
            CEMConfig(sampling=sampling), lower, upper, torch.Generator().manual_seed(0)
        )
        sol = cem.optimize(objective, torch.zeros(3, 2, 2))  # partly outside: clipped
        cand = torch.cat(seen, dim=1)
        assert (cand >= lower).all() and (cand <= upper).all()
        assert (sol >= lower).all() and (sol <= upper).all()


def test_cem_mean_on_a_bound_moves_only_with_clip_sampling():
    lower, upper = torch.tensor([0.0]), torch.tensor([1.0])
    objective = _quadratic(torch.tensor([[1.0]]))
    start = torch.tensor([[0.0]])  # on the lower bound, optimum on the upper one
    sols = {}
    for sampling in ("pets", "clip"):
        cfg = CEMConfig(population=100, elites=10, iterations=10, sampling=sampling)
        cem = CEMOptimizer(cfg, lower, upper, torch.Generator().manual_seed(0))
        sols[sampling] = cem.optimize(objective, start).item()
    assert sols["pets"] == 0.0  # PETS-style: zero variance on the bound (documented)
    assert sols["clip"] > 0.25  # moved off the bound (σ0 = 0.25, so one refit gets ~0.3)


def test_cem_is_deterministic_under_a_generator_seed():
    lower, upper = -torch.ones(5), torch.ones(5)
    opt = torch.full((3, 5), 0.3)

    def run(seed: int) -> torch.Tensor:
        gen = torch.Generator().manual_seed(seed)
        return CEMOptimizer(CEMConfig(), lower, upper, gen).optimize(
            _quadratic(opt), torch.zeros(3, 5)
        )

    assert torch.equal(run(3), run(3))
    assert not torch.equal(run(3), run(4))


def test_cem_ignores_nan_scores():
    lower, upper = -torch.ones(1), torch.ones(1)

    def objective(cand: torch.Tensor) -> torch.Tensor:
        score = -((cand[..., 0] - 0.5) ** 2)
        return torch.where(cand[..., 0] < 0, torch.nan, score)

    gen = torch.Generator().manual_seed(0)
    sol = CEMOptimizer(CEMConfig(iterations=10), lower, upper, gen).optimize(
        objective, torch.zeros(2, 1)
    )
    assert (sol - 0.5).abs().max() < 0.05


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"population": 10, "elites": 11}, "elites must be in \\[1, population=10\\], got 11"),
        ({"elites": 0}, "elites"),
        ({"iterations": 0}, "iterations must be >= 1, got 0"),
        ({"alpha": 1.0}, "alpha must be in \\[0, 1\\), got 1.0"),
        ({"init_var": 0.0}, "init_var must be > 0, got 0.0"),
        ({"min_var": -1.0}, "min_var"),
        ({"sampling": "uniform"}, "sampling must be 'pets' or 'clip', got 'uniform'"),
    ],
)
def test_cem_config_rejects_bad_values(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CEMConfig(**kwargs)


def test_cem_rejects_bad_bounds():
    with pytest.raises(ValueError, match="strictly above"):
        CEMOptimizer(CEMConfig(), torch.zeros(2), torch.tensor([1.0, 0.0]))


def test_planner_config_rejects_bad_values():
    with pytest.raises(ValueError, match="propagation"):
        PlannerConfig(propagation="ts1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="horizon"):
        PlannerConfig(horizon=0)


# -- MPC bookkeeping ----------------------------------------------------------------------------


class _ScaledModel:
    """Member e: ``next = (1 + e) * obs + act + z`` (1-D state), z = sum of the history."""

    def __init__(self, ensemble_size: int) -> None:
        self.ensemble_size = ensemble_size
        self.calls: list[tuple[int, ...]] = []

    def planning_context(self, history: torch.Tensor) -> torch.Tensor:
        return history.sum(dim=(1, 2)).unsqueeze(-1)

    def predict_next_obs(self, obs, act, z, sample=False):
        self.calls.append(tuple(obs.shape))
        scale = 1.0 + torch.arange(self.ensemble_size, dtype=obs.dtype).reshape(-1, 1, 1)
        return scale * obs + act + z


def _reward_next(obs, act, next_obs):
    return next_obs[..., 0]


def _expected_returns(s0, z, cand, scales, mean):
    """Hand-rolled returns ``[n, P]`` for :class:`_ScaledModel` with reward = next state."""
    n, pop, horizon, _ = cand.shape
    out = np.zeros((n, pop))
    for i in range(n):
        for p in range(pop):
            if mean:
                s, total = s0[i], 0.0
                for h in range(horizon):
                    s = np.mean([c * s for c in scales]) + cand[i, p, h, 0] + z[i]
                    total += s
                out[i, p] = total
            else:
                totals = []
                for c in scales:
                    s, total = s0[i], 0.0
                    for h in range(horizon):
                        s = c * s + cand[i, p, h, 0] + z[i]
                        total += s
                    totals.append(total)
                out[i, p] = np.mean(totals)
    return out


@pytest.mark.parametrize("sample", [False, True])
@pytest.mark.parametrize("propagation", ["ts_inf", "mean"])
def test_mpc_returns_follow_particles_members_and_z(propagation, sample):
    model = _ScaledModel(ensemble_size=3)
    assert isinstance(model, PlanningModel)
    cfg = PlannerConfig(
        horizon=4,
        cem=CEMConfig(population=5, elites=2),
        particles=6,
        propagation=propagation,
        sample=sample,
    )
    agent = model_agent(model, _reward_next, np.array([-1.0]), np.array([1.0]), cfg, seed=0)
    gen = torch.Generator().manual_seed(0)
    n = 2
    obs = torch.tensor([[0.5], [-0.3]])
    hist = torch.rand(n, 3, 3, generator=gen)
    z = model.planning_context(hist)
    cand = torch.rand(n, 5, 4, 1, generator=gen) * 2 - 1
    got = agent.score.returns(obs, z, cand)
    want = _expected_returns(
        obs[:, 0].numpy(), z[:, 0].numpy(), cand.numpy(), [1.0, 2.0, 3.0], propagation == "mean"
    )
    np.testing.assert_allclose(got.numpy(), want, rtol=1e-5)
    # One model call per horizon step covers every environment, candidate and particle; without
    # sampling, the coinciding particles of a member are computed once.
    per_member = (6 // 3 if propagation == "ts_inf" else 6) if sample else 1
    rows = n * 5 * per_member
    assert model.calls == [(3, rows, 1)] * 4


def test_mpc_ts_inf_needs_particles_multiple_of_ensemble():
    with pytest.raises(ValueError, match="particles=7 must be a multiple"):
        model_agent(
            _ScaledModel(5),
            _reward_next,
            np.array([-1.0]),
            np.array([1.0]),
            PlannerConfig(particles=7),
        )


def test_mpc_warm_start_shifts_the_plan():
    model = TruePendulumModel(ensemble_size=2)
    spec = get_family("pendulum")
    cfg = PlannerConfig(
        horizon=5, cem=CEMConfig(population=20, elites=5, iterations=2), particles=2
    )
    agent = model_agent(model, spec.reward_fn, np.array([-2.0]), np.array([2.0]), cfg, seed=0)
    agent.reset(3)
    assert torch.equal(agent.plan, torch.zeros(3, 5, 1))
    seen = []
    real_optimize = agent.optimizer.optimize

    def spy(objective, init_mean):
        seen.append(init_mean.clone())
        sol = real_optimize(objective, init_mean)
        seen.append(sol.clone())
        return sol

    agent.optimizer.optimize = spy
    obs = np.tile(np.array([[-1.0, 0.0, 0.0]], dtype=np.float32), (3, 1))
    hist = np.zeros((3, 10, 7), dtype=np.float32)
    a0 = agent.act(obs, hist)
    agent.act(obs, hist)
    first_plan, second_init = seen[1], seen[2]
    np.testing.assert_array_equal(a0, first_plan[:, 0].numpy())
    assert torch.equal(second_init[:, :-1], first_plan[:, 1:])
    assert torch.equal(second_init[:, -1], torch.zeros(3, 1))  # middle of [-2, 2]
    agent.reset(3)
    assert torch.equal(agent.plan, torch.zeros(3, 5, 1))


# -- The true pendulum --------------------------------------------------------------------------


def test_true_pendulum_matches_gymnasium_pendulum():
    env = gym.make("Pendulum-v1", g=10.0)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    model = TruePendulumModel()
    for _ in range(100):
        act = rng.uniform(-3, 3, size=1).astype(np.float32)  # beyond the bounds: clipped
        next_obs, *_ = env.step(act)
        pred = model.predict_next_obs(
            torch.tensor(obs).reshape(1, 1, 3), torch.tensor(act).reshape(1, 1, 1), None
        )
        np.testing.assert_allclose(pred.reshape(3).numpy(), next_obs, atol=1e-4)
        obs = next_obs


def test_true_pendulum_matches_family_env_per_setting():
    spec = get_family("pendulum")
    settings = [spec.settings("test")[i] for i in (0, 8, 15)]
    model = TruePendulumModel([s["mass"] for s in settings], [s["length"] for s in settings])
    envs = [make("pendulum", "test", seed=i, params=s) for i, s in enumerate(settings)]
    obs = np.stack([env.reset()[0] for env in envs])
    z = model.planning_context(torch.zeros(3, 10, 7))
    assert z.shape == (3, 2)
    rng = np.random.default_rng(0)
    for _ in range(50):
        act = rng.uniform(-2, 2, size=(3, 1)).astype(np.float32)
        next_obs = np.stack([env.step(a)[0] for env, a in zip(envs, act, strict=True)])
        pred = model.predict_next_obs(torch.tensor(obs)[None], torch.tensor(act)[None], z[None])
        np.testing.assert_allclose(pred[0].numpy(), next_obs, atol=1e-4)
        obs = next_obs


@pytest.mark.parametrize("seed", [0, 1])
def test_mpc_with_true_model_swings_the_pendulum_up(seed):
    """Swing-up of the standard pendulum (m = l = 1) from hanging down, 200 steps.

    Measured on this env (seeds 0-4): doing nothing scores -1,730 to -1,890 and uniform random
    torques -1,540 to -1,850. This small planner (horizon 20, 100 candidates, 20 elites,
    3 iterations) scores -404 to -433 on seeds 0-3 (with ``sampling="clip"``: -254 to -391);
    the paper's settings reach -237 to -370. A return above -600 and an angle within 0.3 rad of
    upright over the last 50 steps mean it swung up and balanced (a swing-up that fails scores
    below -1,000); the margin to -600 absorbs seed-to-seed variation. About 1 s per seed.
    """
    spec = get_family("pendulum")
    env_id = spec.settings("train").index({"mass": 1.0, "length": 1.0})
    cfg = PlannerConfig(
        horizon=20, cem=CEMConfig(population=100, elites=20, iterations=3), particles=1
    )
    agent = model_agent(
        TruePendulumModel(), spec.reward_fn, np.array([-2.0]), np.array([2.0]), cfg, seed=seed
    )
    (traj,) = collect("pendulum", "train", 1, agent, seed=seed, env_ids=[env_id])
    theta = np.arctan2(traj.obs[:, 1], traj.obs[:, 0])
    assert abs(abs(theta[0]) - np.pi) < np.pi / 8  # started hanging down
    assert traj.episode_return > -600
    assert np.abs(theta[-50:]).max() < 0.3
    assert np.abs(traj.act).max() <= 2.0


# -- bfloat16 planning ---------------------------------------------------------------------------


def _paper_sized_pendulum_agent(precision: str) -> MPCAgent:
    from ria_core import Config
    from ria_core.method.factory import build_model, make_agent

    torch.manual_seed(0)
    cfg = Config.for_scale("paper", env="pendulum", method="ria")
    cfg = cfg.replace(planner={"horizon": 30, "precision": precision})
    return make_agent(build_model(cfg).eval(), cfg, seed=0)


def test_bfloat16_planning_keeps_the_candidate_ranking():
    """bfloat16 matmuls change each candidate's model return by a little (states stay float32)
    and leave the elite set nearly unchanged. Tolerances: 5% relative per return, and at least
    85% of the 50 elites shared (measured: 0.3% and 90-94% on a random paper-sized model)."""
    gen = torch.Generator().manual_seed(1)
    obs, z = torch.randn(4, 3, generator=gen), torch.randn(4, 10, generator=gen)
    cand = torch.rand(4, 200, 30, 1, generator=gen) * 4 - 2
    with torch.inference_mode():
        ret = {
            p: _paper_sized_pendulum_agent(p).score.returns(obs, z, cand)
            for p in ("float32", "bfloat16")
        }
    ref, low = ret["float32"], ret["bfloat16"]
    assert low.dtype == torch.float32
    assert not torch.equal(ref, low)  # bfloat16 really ran
    assert ((ref - low).abs() / ref.abs()).max() < 0.05
    overlap = [
        len(set(ref[i].topk(50).indices.tolist()) & set(low[i].topk(50).indices.tolist())) / 50
        for i in range(len(ref))
    ]
    assert min(overlap) >= 0.85


def test_planning_precision_resolves_and_rejects_bad_values():
    from ria_core.planning import resolve_precision

    assert resolve_precision("auto", torch.device("cpu")) in ("float32", "bfloat16")
    assert resolve_precision("float32", torch.device("cpu")) == "float32"
    assert _paper_sized_pendulum_agent("bfloat16").score.precision == "bfloat16"
    with pytest.raises(
        ValueError, match="precision must be 'float32', 'bfloat16' or 'auto', got 'half'"
    ):
        PlannerConfig(precision="half")


def test_planning_in_env_chunks_gives_the_same_returns():
    """max_rows splits the environments into passes; each row's arithmetic is unchanged."""
    gen = torch.Generator().manual_seed(2)
    obs, z = torch.randn(5, 3, generator=gen), torch.randn(5, 10, generator=gen)
    cand = torch.rand(5, 200, 30, 1, generator=gen) * 4 - 2
    agent = _paper_sized_pendulum_agent("float32")
    with torch.inference_mode():
        agent.score.max_rows = None
        whole = agent.score.returns(obs, z, cand)
        agent.score.max_rows = 400  # two environments per pass: 2 + 2 + 1
        chunked = agent.score.returns(obs, z, cand)
    torch.testing.assert_close(chunked, whole, rtol=1e-6, atol=1e-4)
    assert _paper_sized_pendulum_agent("float32").score.max_rows == 1024  # "auto" on a CPU
    assert _paper_sized_pendulum_agent("bfloat16").score.max_rows is None
    with pytest.raises(ValueError, match="max_rows must be a positive int"):
        PlannerConfig(max_rows=0)


def test_auto_precision_follows_the_cpu(monkeypatch):
    from ria_core.planning import resolve_precision

    cpu = torch.device("cpu")
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)
    assert resolve_precision("auto", cpu) == "float32"  # emulated bfloat16 would be slower
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: True)
    assert resolve_precision("auto", cpu) == "bfloat16"
    assert resolve_precision("float32", cpu) == "float32"


def test_the_agent_plans_with_any_score_function_and_no_model():
    """MPCAgent sees only a Scorer: a score that peaks where every action is 0.3 (and asks
    nothing of a model) is all it needs, and it is asked once per real step."""

    class Target:
        device = torch.device("cpu")
        steps = 0

        def __call__(self, obs, history):
            self.steps += 1
            return lambda cand: -((cand - 0.3) ** 2).sum(dim=(-2, -1))  # [n, P, H, da] -> [n, P]

    score = Target()
    assert isinstance(score, Scorer)
    cfg = PlannerConfig(horizon=4, cem=CEMConfig(population=64, elites=8, iterations=5))
    agent = MPCAgent(score, np.array([-1.0]), np.array([1.0]), cfg, seed=0)
    obs, history = np.zeros((2, 3), np.float32), np.zeros((2, 10, 7), np.float32)
    first = agent.act(obs, history)
    second = agent.act(obs, history)
    assert score.steps == 2 and first.shape == (2, 1)
    np.testing.assert_allclose(second, 0.3, atol=0.05)
