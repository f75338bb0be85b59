"""The teaching objects of chapters 3, 5 and 6 (ria_core.teaching.demos) do what they say."""

import numpy as np
import pandas as pd
import torch

from ria_core import Config, acde
from ria_core.teaching.demos import (
    CountingModel,
    LinearToy,
    RecordingObjective,
    TwoBumps,
    acde_per_pair_loop,
    best_time,
    collected_transitions,
    config_field,
    networks_reached,
)


def test_linear_toy_acde_is_its_closed_form_at_any_states():
    toy = LinearToy.random(3, 1, 2, torch.Generator().manual_seed(0))
    obs, act = torch.randn(32, 3, dtype=torch.float64), torch.randn(32, 1, dtype=torch.float64)
    z = torch.randn(5, 2, dtype=torch.float64)
    d = acde(toy.mean_fn, obs, act, z)
    assert torch.allclose(d, toy.closed_form_acde(z), atol=1e-12)
    assert torch.allclose(acde(toy.mean_fn, 5 + 3 * obs, act, z), d, atol=1e-12)


def test_the_per_pair_loop_agrees_with_acde():
    toy = LinearToy.random(3, 1, 2, torch.Generator().manual_seed(1))
    obs, act = torch.randn(16, 3, dtype=torch.float64), torch.randn(16, 1, dtype=torch.float64)
    z = torch.randn(4, 2, dtype=torch.float64)
    loop = acde_per_pair_loop(toy.mean_fn, obs, act, z)
    assert torch.allclose(loop.double(), acde(toy.mean_fn, obs, act, z), atol=1e-6)


def test_best_time_is_the_smallest_of_its_repeats():
    calls = []
    assert best_time(lambda: calls.append(1), repeats=3) >= 0
    assert len(calls) == 3


def test_config_field_and_collected_transitions():
    cfg = Config.for_scale("study")
    assert config_field(cfg, "model.z_dim") == cfg.model.z_dim
    assert config_field(cfg, "planner.cem.population") == cfg.planner.cem.population
    assert collected_transitions(cfg, 200) == cfg.iterations * cfg.episodes_per_iteration * 200


def test_networks_reached_reads_the_reaching_rows_only():
    flow = pd.DataFrame(
        {
            "method": ["ria", "ria", "ria", "pets"],
            "term": ["dist", "dist", "dist", "dist"],
            "network": ["encoder", "dynamics", "head", "dynamics"],
            "reaches": [True, True, False, True],
        }
    )
    assert networks_reached(flow, "ria", "dist") == {"encoder", "dynamics"}
    assert networks_reached(flow, "ria", "nll") == set()


def test_two_bumps_is_highest_at_its_first_peak_and_recording_keeps_populations():
    bumps = TwoBumps()
    assert (
        float(bumps(bumps.peaks[0]))
        > float(bumps(bumps.peaks[1]))
        > float(bumps(torch.tensor([2.0, -2.0])))
    )
    rec = RecordingObjective(bumps)
    cand = torch.randn(1, 7, 2)
    assert rec(cand).shape == (1, 7)
    cand += 1  # the recorded copy does not change with the caller's tensor
    assert len(rec.populations) == 1 and not torch.equal(rec.populations[0], cand[0])


class _Model:
    ensemble_size = 2

    def planning_context(self, history):
        return history

    def predict_next_obs(self, obs, act, z, sample=False):
        return obs + act


def test_counting_model_counts_calls_and_rows():
    counter = CountingModel(_Model())
    assert counter.ensemble_size == 2
    counter.planning_context(np.zeros(3))
    out = counter.predict_next_obs(torch.zeros(2, 5, 3), torch.ones(2, 5, 3), None)
    assert counter.context_calls == 1 and counter.predict_rows == [(2, 5)]
    assert torch.equal(out, torch.ones(2, 5, 3))
