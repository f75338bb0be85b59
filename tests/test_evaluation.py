"""Evaluation helpers: which settings are evaluated, how returns are summarised, the errors."""

import numpy as np
import torch

from ria_core import Config, train
from ria_core.envs import get_family
from ria_core.experiment.evaluation import (
    heldout_data,
    open_loop_errors,
    pick_settings,
    prediction_error,
    summarise_returns,
)
from ria_core.method.data import Trajectory


def test_pick_settings_spreads_over_groups():
    groups = get_family("pendulum").test_groups
    picked = pick_settings(Config.for_scale("smoke", eval_settings=4))
    assert len(picked) == 4
    assert all(any(i in g for i in picked) for g in groups)
    assert pick_settings(Config.for_scale("smoke", eval_settings=None)) == list(range(16))


def _traj(env_id, ret):
    z = np.zeros((2, 1))
    return Trajectory(z, z, z, np.array([ret, 0.0]), {}, env_id, "test")


def test_summarise_returns_by_setting_and_group():
    trajs = [_traj(0, -10.0), _traj(0, -20.0), _traj(1, -30.0), _traj(5, -100.0)]
    s = summarise_returns(trajs, [[0, 1], [5, 6]])
    assert s["per_setting"] == {0: -15.0, 1: -30.0, 5: -100.0}
    assert s["per_group"][0] == {"group": 0, "mean": -20.0, "std": np.std([-10, -20, -30])}
    assert s["per_group"][1]["mean"] == -100.0
    assert s["mean"] == -40.0 and s["episodes"] == 4


def test_prediction_error_matches_a_hand_computation():
    cfg = Config.for_scale("smoke", method="pets", iterations=1, collect="random")
    result = train(cfg, progress=False)
    data = heldout_data(cfg, "test", seed=5)
    err = prediction_error(result.model, data)
    b = data.batch(np.arange(len(data)))
    with torch.no_grad():
        E = result.model.ensemble_size
        pred = result.model.predict_next_obs(
            b.obs.expand(E, -1, -1), b.act.expand(E, -1, -1), None
        ).mean(0)
    assert np.isclose(err, float(((pred - b.next_obs) ** 2).mean()), rtol=1e-5)
    curve = open_loop_errors(result.model, data, horizon=4)
    assert len(curve) == 4 and all(c >= 0 for c in curve)
