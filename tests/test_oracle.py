"""The true-physics planning model is the pendulum family's physics, setting by setting.

``TruePendulumModel`` is what ``bench/planner_budget.py`` plans with to choose the planner's
budget, so its physics must be the family env's, not only gymnasium's default pendulum: the
family changes gymnasium's ``m`` and ``l`` and nothing else, and the oracle, given the same
observation and action, predicts the env's next observation and its reward.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.envs.classic_control.pendulum import PendulumEnv

from ria_core.envs import get_family, make
from ria_core.planning import PlannerConfig, TruePendulumModel, model_agent

SPEC = get_family("pendulum")
# A training setting inside the box and the test settings at its two far corners: the
# lightest-longest (mass 0.2, length 1.8) and the heaviest-shortest (mass 1.8, length 0.2).
SETTINGS = [
    ("train", {"mass": 0.8, "length": 1.15}),
    ("test", {"mass": 0.2, "length": 1.8}),
    ("test", {"mass": 1.8, "length": 0.2}),
]


@pytest.mark.parametrize(("split", "params"), SETTINGS)
def test_family_changes_only_mass_and_length(split, params):
    """Every other constant of the family's env is gymnasium's default, as the oracle's are."""
    assert SPEC.index_of(params, split) >= 0  # a real setting of the split
    base = make("pendulum", split, seed=0, params=params).base_env
    default = PendulumEnv()
    oracle = TruePendulumModel(**params)
    assert (base.m, base.l) == (params["mass"], params["length"])
    for name in ("g", "dt", "max_speed", "max_torque"):
        assert getattr(base, name) == getattr(default, name) == getattr(oracle, name), name
    changed = {
        k for k, v in vars(base).items() if isinstance(v, float | int) and vars(default)[k] != v
    }
    assert changed <= {"m", "l"}, changed


@pytest.mark.parametrize(("split", "params"), SETTINGS)
def test_oracle_matches_the_family_env_step_for_step(split, params):
    """From each real observation and action, the oracle's next observation and the family's
    reward function agree with the env's (float32 against the env's float64 state: 1e-5).
    Torques beyond the bounds are sent too: both clip them."""
    env = make("pendulum", split, seed=3, params=params)
    oracle = TruePendulumModel(**params)
    obs, info = env.reset()
    assert info["params"] == params
    rng = np.random.default_rng(0)
    for _ in range(SPEC.episode_length):
        act = rng.uniform(-3.0, 3.0, size=1).astype(np.float32)
        next_obs, rew, *_ = env.step(act)
        o, a = torch.tensor(obs), torch.tensor(act)
        pred = oracle.predict_next_obs(o, a, None)
        np.testing.assert_allclose(pred.numpy(), next_obs, rtol=0, atol=1e-5)
        np.testing.assert_allclose(float(SPEC.reward_fn(o, a, pred)), rew, rtol=1e-5, atol=1e-5)
        obs = next_obs


def test_per_environment_oracle_is_each_settings_oracle():
    """One oracle over several settings (its ``z`` = true mass and length, as the planner
    lays it out per row) predicts what the one-setting oracles predict."""
    params = [p for _, p in SETTINGS]
    oracle = TruePendulumModel([p["mass"] for p in params], [p["length"] for p in params])
    z = oracle.planning_context(torch.zeros(len(params), 10, 7))
    gen = torch.Generator().manual_seed(0)
    theta = torch.rand(len(params), 5, generator=gen) * 6.28
    obs = torch.stack([theta.cos(), theta.sin(), torch.randn(len(params), 5, generator=gen)], -1)
    act = torch.rand(len(params), 5, 1, generator=gen) * 4 - 2
    joint = oracle.predict_next_obs(obs, act, z[:, None].expand(-1, 5, -1))
    for i, p in enumerate(params):
        alone = TruePendulumModel(**p).predict_next_obs(obs[i], act[i], None)
        torch.testing.assert_close(joint[i], alone)


def test_bfloat16_planning_leaves_the_oracle_unchanged():
    """``precision="bfloat16"`` runs the model's matrix products under autocast; the oracle
    has none (its physics is elementwise), so its plans are bit-identical: the oracle cannot
    measure what bfloat16 does to returns (``bench/planner_budget.py`` says so)."""
    params = [p for _, p in SETTINGS]
    low, high = SPEC.action_bounds()
    obs = np.tile(np.array([[-1.0, 0.0, 0.0]], np.float32), (len(params), 1))
    history = np.zeros((len(params), 10, 7), np.float32)
    actions = {}
    for precision in ("float32", "bfloat16"):
        oracle = TruePendulumModel([p["mass"] for p in params], [p["length"] for p in params])
        cfg = PlannerConfig(horizon=10, particles=1, precision=precision)
        agent = model_agent(oracle, SPEC.reward_fn, low, high, cfg, seed=0)
        actions[precision] = agent.act(obs, history)
    np.testing.assert_array_equal(actions["float32"], actions["bfloat16"])
