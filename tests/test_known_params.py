"""The known-parameters control: z is the setting's parameters scaled to the training box."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ria_core.envs import get_family
from ria_core.method.config import Config, ModelConfig
from ria_core.method.data import TransitionDataset
from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.factory import build_dynamics, build_model, load_model
from ria_core.method.methods import MethodSpec, get_method
from ria_core.method.rollout import RandomPolicy, collect
from ria_core.planning.scoring import ModelScorer


def test_param_box_is_the_training_extremes_in_name_order():
    low, high = get_family("pendulum").param_box()
    np.testing.assert_allclose(low, [0.75, 0.75])
    np.testing.assert_allclose(high, [1.25, 1.25])


def test_known_context_scales_the_box_to_minus_one_one():
    model = build_model(Config.for_scale("smoke", method="known_params"))
    params = torch.tensor([[0.75, 1.25], [1.0, 1.0], [0.2, 1.8]])
    z = model.encode(torch.zeros(3, model.history_len, 7), params)
    # (p - 0.75) / 0.5 * 2 - 1: 0.75 -> -1, 1.25 -> 1, 1.0 -> 0, 0.2 -> -3.2, 1.8 -> 3.2
    expected = torch.tensor([[-1.0, 1.0], [0.0, 0.0], [-3.2, 3.2]])
    torch.testing.assert_close(z, expected)
    assert model.encoder is None and model.head is None


def test_known_params_needs_params_and_a_box():
    model = build_model(Config.for_scale("smoke", method="known_params"))
    with pytest.raises(ValueError, match="known parameters"):
        model.encode(torch.zeros(2, model.history_len, 7))
    with pytest.raises(ValueError, match="param_box"):
        ContextualDynamics(3, 1, ModelConfig(), get_method("known_params"))
    with pytest.raises(ValueError, match="no relation or dist loss"):
        MethodSpec(
            "bad",
            "known z with a relation loss",
            uses_context=True,
            z_injection=None,
            relation="trajectory",
            dist="none",
            context_source="known",
        )


def test_other_methods_ignore_params():
    model = build_dynamics(3, 1, ModelConfig(z_dim=4), get_method("ria")).eval()
    history = torch.randn(2, model.history_len, 7)
    z0 = model.encode(history)
    z1 = model.encode(history, torch.ones(2, 2))
    torch.testing.assert_close(z0, z1)


def test_batch_params_follow_each_trajectory(tmp_path):
    spec = get_family("pendulum")
    low, high = spec.action_bounds()
    trajs = collect("pendulum", "train", 3, RandomPolicy(low, high, seed=0), seed=0)
    ds = TransitionDataset(history_len=4)
    ds.add(trajs)
    assert ds.param_names == spec.param_names
    index = np.array([0, len(trajs[0]), len(trajs[0]) + len(trajs[1])])
    batch = ds.batch(index)
    for row, t in zip(batch.params, trajs, strict=True):
        np.testing.assert_allclose(row.numpy(), spec.param_vector(t.params))


def test_checkpoint_keeps_the_box(tmp_path):
    model = build_model(Config.for_scale("smoke", method="known_params"))
    model.save(tmp_path / "model.pt")
    back = load_model(tmp_path / "model.pt")
    assert back.param_box == model.param_box
    params = torch.tensor([[0.5, 1.5]])
    torch.testing.assert_close(back.known_context(params), model.known_context(params))


class _Recorder:
    """A model stand-in that records what the scorer hands planning_context."""

    ensemble_size = 1
    method = get_method("known_params")

    def __init__(self) -> None:
        self.seen = []

    def parameters(self):
        return iter([torch.zeros(1)])

    def planning_context(self, history, params=None):
        self.seen.append(params)
        return None


def test_scorer_passes_the_settings_it_was_told():
    rec = _Recorder()
    scorer = ModelScorer(rec, lambda o, a, n: o.sum(-1))
    scorer(torch.zeros(2, 3), torch.zeros(2, 4, 7))
    assert rec.seen[-1] is None
    scorer.set_settings(np.array([[0.2, 1.6], [1.8, 0.4]], dtype=np.float32))
    scorer(torch.zeros(2, 3), torch.zeros(2, 4, 7))
    torch.testing.assert_close(rec.seen[-1], torch.tensor([[0.2, 1.6], [1.8, 0.4]]))


class _SettingsPolicy(RandomPolicy):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.settings = []

    def set_settings(self, params):
        self.settings.append(params)


def test_collect_tells_a_policy_the_settings_of_its_episodes():
    spec = get_family("pendulum")
    low, high = spec.action_bounds()
    policy = _SettingsPolicy(low, high, seed=0)
    trajs = collect("pendulum", "test", 2, policy, seed=3, env_ids=[0, 5])
    told = np.concatenate(policy.settings)
    expected = np.stack([spec.param_vector(t.params) for t in trajs])
    np.testing.assert_allclose(told, expected)
