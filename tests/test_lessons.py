"""The experiments of chapters 1, 2 and 4 (ria_core.teaching.lessons), and the pipeline figure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ria_core.envs import make
from ria_core.teaching import lessons
from ria_core.teaching.causal import TransitionSCM, cde_closed_form
from ria_core.teaching.pipeline import ARROWS, BLOCKS, draw_pipeline, main

# --- chapter 1 -----------------------------------------------------------------------------


def test_rollout_is_the_seeded_reset_then_the_steps():
    env = make("pendulum")
    actions = np.zeros((5, 1), np.float32)
    params = {"mass": 1.0, "length": 1.0}
    first = lessons.replay_actions(env, actions, seed=1, params=params)
    assert first.shape == (6, 3)
    np.testing.assert_array_equal(
        first, lessons.replay_actions(env, actions, seed=1, params=params)
    )


def test_the_measured_torque_gain_is_three_over_m_l_squared():
    env = make("pendulum")
    for params in ({"mass": 1.0, "length": 1.0}, {"mass": 0.5, "length": 0.8}):
        expected = 3 / (params["mass"] * params["length"] ** 2)
        assert lessons.torque_gain(env, params) == pytest.approx(expected, rel=1e-3)


def test_a_longer_pendulum_swings_more_slowly_and_at_the_theory_s_period():
    env = make("pendulum")
    free = np.zeros((120, 1), np.float32)
    changes = {}
    for length in (0.5, 1.8):
        obs = lessons.replay_actions(env, free, seed=1, params={"mass": 1.0, "length": length})
        changes[length] = lessons.sign_changes(lessons.angle_from_bottom(obs))
    assert len(changes[0.5]) > len(changes[1.8])
    period = 2 * np.mean(np.diff(changes[1.8])) * lessons.PENDULUM_DT
    omega = lessons.free_swing_frequency({"length": 1.8})
    assert omega == pytest.approx(math.sqrt(3 * 10 / (2 * 1.8)))
    assert period == pytest.approx(2 * math.pi / omega, abs=0.1)


def test_the_crippled_joint_is_the_one_whose_action_changes_nothing():
    env = make("cripple_halfcheetah", split="test", seed=7)
    _, info = env.reset()
    baseline = lessons.observe_after(env, info["params"], None)
    effect = [
        np.abs(lessons.observe_after(env, info["params"], j) - baseline).max() for j in range(6)
    ]
    assert int(np.argmin(effect)) == info["params"]["crippled_joint"]
    assert sorted(effect)[1] > 100 * min(effect) + 1e-6


# --- chapter 2 -----------------------------------------------------------------------------


def test_cde_estimates_agree_without_a_confounder_and_format_as_lines():
    scm = TransitionSCM(z_levels=(-1.0, -0.5, 0.5, 1.0))
    est = lessons.cde_estimates(scm, 0.5, -0.3, 1.0, -1.0, 20_000, 50_000, np.random.default_rng(0))
    assert list(est) == ["exact", "do", "ols", "knn"]
    assert est["exact"] == (pytest.approx(cde_closed_form(scm, 0.5, -0.3, 1.0, -1.0)), 0.0)
    for key in ("do", "ols"):
        value, se = est[key]
        assert abs(value - est["exact"][0]) < 4 * se + 1e-3, key
    text = lessons.format_cde_estimates(est)
    assert len(text.splitlines()) == 4 and "+-" in text.splitlines()[1]
    assert "+-" not in text.splitlines()[0]


# --- chapter 4 -----------------------------------------------------------------------------


def test_clustered_contexts_and_their_base_rate():
    z, same = lessons.clustered_contexts(n_clusters=4, per_cluster=8, dim=10)
    assert z.shape == (32, 10) and same.shape == (32, 32) and bool(same.diagonal().all())
    p = 7 / 31
    assert lessons.base_rate_loss(same) == pytest.approx(
        -(p * math.log(p) + (1 - p) * math.log(1 - p))
    )


def test_the_concat_head_ends_at_the_base_rate_and_the_symmetric_one_below_it():
    z, same = lessons.clustered_contexts()
    concat = lessons.fit_head_and_measure("concat", z, same, steps=600)
    symmetric = lessons.fit_head_and_measure("symmetric", z, same, steps=600)
    assert concat["loss"] == pytest.approx(concat["base-rate loss"], abs=1e-3)
    assert abs(concat["pair AUROC"] - 0.5) < 0.1 and concat["gradient norm to z"] < 1e-3
    assert symmetric["loss"] < 0.5 * symmetric["base-rate loss"]
    assert symmetric["pair AUROC"] > 0.95 and symmetric["gradient norm to z"] > 1e-2


def test_head_notes_say_offset_for_a_flat_head_and_compare_otherwise():
    import pandas as pd

    row = {
        "head": "concat",
        "mean logit, same trajectory": -1.0,
        "mean logit, same env, other trajectory": -1.0,
        "mean logit, different env": -1.0,
        "pair AUROC, same env": 0.5,
        "MI estimate (nats)": 2.0,
        "control: different env": 2.0,
    }
    other = dict(row, head="symmetric", **{"mean logit, same trajectory": 2.0})
    other["MI estimate (nats)"] = 5.0
    notes = lessons.head_notes(pd.DataFrame([row, other], index=["ria", "ria_symmetric"]))
    flat, varied = notes.splitlines()
    assert "`ria`" in flat and "offset, not information" in flat
    assert "`ria_symmetric`" in varied and "is above the control" in varied


# --- the introduction's figure ---------------------------------------------------------------


def test_the_pipeline_names_every_part_of_the_method():
    labels = " ".join(text for _, _, text, _ in BLOCKS.values())
    for part in (
        "encoder",
        "context",
        "dynamics model",
        "relational head",
        "ACDE",
        "weights",
        "relation loss",
        "CEM",
        "MPC",
        "data",
    ):
        assert part in labels, part
    assert all(a in BLOCKS and b in BLOCKS for a, b, _ in ARROWS)


def test_the_pipeline_svg_is_written_and_reproducible(tmp_path):
    import matplotlib.pyplot as plt

    plt.close(draw_pipeline())
    first = main([str(tmp_path / "a.svg")]).read_bytes()
    second = main([str(tmp_path / "b.svg")]).read_bytes()
    assert first == second and first.lstrip().startswith(b"<?xml")
