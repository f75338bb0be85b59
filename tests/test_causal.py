"""The one-transition SCM: do() semantics, eq. 3 == eq. 4 without a confounder, bias with one."""

from __future__ import annotations

import dataclasses

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from ria_core.teaching.causal import (
    TransitionSCM,
    cde_by_conditioning,
    cde_by_intervention,
    cde_closed_form,
    draw_causal_graph,
    total_effect_closed_form,
)

# A query point inside the observational support (so eq. 4 is estimable) and two environments.
S, A, ZJ, ZK = 0.5, -0.3, 1.0, -1.0
N_DO = 50_000
N_OBS = 100_000
# 4.5 standard errors: a false alarm has probability < 1e-5 per comparison, while any real
# discrepancy of the size the confounder causes (~0.7 here) is hundreds of standard errors.
K_SE = 4.5


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def test_unconfounded_intervention_equals_conditioning_equals_closed_form(rng):
    scm = TransitionSCM(confounded=False)
    truth = cde_closed_form(scm, S, A, ZJ, ZK)
    assert truth == pytest.approx((scm.next_z + scm.next_sz * S) * (ZJ - ZK))
    assert cde_closed_form(scm, S, A, ZJ, ZK, kind="observational") == pytest.approx(truth)

    do_est, do_se = cde_by_intervention(scm, S, A, ZJ, ZK, N_DO, rng, return_se=True)
    obs_est, obs_se = cde_by_conditioning(scm, S, A, ZJ, ZK, N_OBS, rng, return_se=True)
    # The reported standard errors should match the analytic one for the interventional estimate.
    assert do_se == pytest.approx(np.sqrt(2 / N_DO) * scm.next_state_std_under_do(), rel=0.05)
    assert abs(do_est - truth) < K_SE * do_se
    assert abs(obs_est - truth) < K_SE * obs_se
    assert abs(do_est - obs_est) < K_SE * np.hypot(do_se, obs_se)


def test_unconfounded_knn_conditioning_is_close(rng):
    # The model-free estimate carries a smoothing bias on top of its noise: allow 0.1 extra.
    scm = TransitionSCM(confounded=False)
    est, se = cde_by_conditioning(
        scm, S, A, ZJ, ZK, N_OBS, rng, method="knn", k_neighbors=300, return_se=True
    )
    assert abs(est - cde_closed_form(scm, S, A, ZJ, ZK)) < K_SE * se + 0.1


def test_confounded_conditioning_is_biased(rng):
    scm = TransitionSCM(confounded=True)
    truth = cde_closed_form(scm, S, A, ZJ, ZK)
    biased = cde_closed_form(scm, S, A, ZJ, ZK, kind="observational")
    assert abs(truth - biased) > 0.5  # the default SCM has a sizeable bias, by design

    do_est, do_se = cde_by_intervention(scm, S, A, ZJ, ZK, N_DO, rng, return_se=True)
    obs_est, obs_se = cde_by_conditioning(scm, S, A, ZJ, ZK, N_OBS, rng, return_se=True)
    # Intervening still recovers the truth; conditioning recovers the *biased* closed form.
    assert abs(do_est - truth) < K_SE * do_se
    assert abs(obs_est - biased) < K_SE * obs_se
    margin = 0.5
    assert abs(do_est - obs_est) > margin
    assert abs(do_est - obs_est) > 20 * np.hypot(do_se, obs_se)


def test_bias_needs_the_collider_path():
    # Without Z -> S_t, conditioning on S_t opens no path from Z to S_{t+1}: no bias.
    scm = dataclasses.replace(TransitionSCM(confounded=True), state_z=0.0)
    assert cde_closed_form(scm, S, A, ZJ, ZK, kind="observational") == pytest.approx(
        cde_closed_form(scm, S, A, ZJ, ZK)
    )


def test_closed_form_broadcasts_over_states():
    scm = TransitionSCM()
    s = np.linspace(-1, 1, 5)
    out = cde_closed_form(scm, s, 0.0, ZJ, ZK)
    assert isinstance(out, np.ndarray) and out.shape == (5,)
    np.testing.assert_allclose(out, (scm.next_z + scm.next_sz * s) * (ZJ - ZK))
    with pytest.raises(ValueError):
        cde_closed_form(scm, S, A, ZJ, ZK, kind="nope")


def test_do_cuts_incoming_arrows(rng):
    scm = TransitionSCM(confounded=True)
    n = 20_000
    obs = scm.sample(n, rng)
    # Observationally, Z -> S_t makes S depend on Z.
    assert np.corrcoef(obs["Z"], obs["S"])[0, 1] > 0.3
    out = scm.sample(n, rng, do={"S": 0.7})
    np.testing.assert_array_equal(out["S"], 0.7)  # constant, hence independent of Z and U
    # Arrows OUT of S are kept: A still follows the policy from the intervened S.
    resid = out["A"] - scm.policy_s * 0.7 - scm.policy_z * out["Z"]
    assert abs(resid.mean()) < 0.05 and resid.std() == pytest.approx(scm.policy_noise, rel=0.05)
    # do(A) cuts S -> A and Z -> A but leaves Z -> S.
    out = scm.sample(n, rng, do={"A": -1.0})
    np.testing.assert_array_equal(out["A"], -1.0)
    assert np.corrcoef(out["Z"], out["S"])[0, 1] > 0.3
    # An array value is allowed, one per sample.
    vals = np.linspace(-1, 1, n)
    np.testing.assert_array_equal(scm.sample(n, rng, do={"Z": vals})["Z"], vals)
    with pytest.raises(ValueError):
        scm.sample(10, rng, do={"S_next": 0.0})


def test_do_leaves_other_noises_untouched():
    # Interventions replace equations, they do not reshuffle the random stream.
    scm = TransitionSCM()
    a = scm.sample(100, np.random.default_rng(0))
    b = scm.sample(100, np.random.default_rng(0), do={"A": 0.0})
    np.testing.assert_array_equal(a["S"], b["S"])
    np.testing.assert_array_equal(a["Z"], b["Z"])


def test_unconfounded_ignores_u():
    scm = TransitionSCM(confounded=False)
    a = scm.sample(100, np.random.default_rng(0))
    b = scm.sample(100, np.random.default_rng(0), do={"U": 5.0})
    np.testing.assert_array_equal(a["S_next"], b["S_next"])


def test_z_levels():
    scm = TransitionSCM(z_levels=(-1.0, 0.0, 2.0))
    z = scm.sample(3000, np.random.default_rng(0))["Z"]
    assert set(np.unique(z)) == {-1.0, 0.0, 2.0}
    est = cde_by_conditioning(scm, S, A, 2.0, -1.0, 50_000, np.random.default_rng(1))
    assert est == pytest.approx(cde_closed_form(scm, S, A, 2.0, -1.0), abs=0.05)


def test_determinism_under_seed():
    scm = TransitionSCM(confounded=True)
    a = scm.sample(500, np.random.default_rng(7), do={"Z": 1.0})
    b = scm.sample(500, np.random.default_rng(7), do={"Z": 1.0})
    c = scm.sample(500, np.random.default_rng(8), do={"Z": 1.0})
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["S_next"], c["S_next"])
    e1 = cde_by_intervention(scm, S, A, ZJ, ZK, 1000, np.random.default_rng(3))
    e2 = cde_by_intervention(scm, S, A, ZJ, ZK, 1000, np.random.default_rng(3))
    assert e1 == e2
    e1 = cde_by_conditioning(scm, S, A, ZJ, ZK, 1000, np.random.default_rng(3), method="knn")
    e2 = cde_by_conditioning(scm, S, A, ZJ, ZK, 1000, np.random.default_rng(3), method="knn")
    assert e1 == e2


def test_conditioning_accepts_presampled_data(rng):
    scm = TransitionSCM()
    data = scm.sample(5000, rng)
    e1 = cde_by_conditioning(scm, S, A, ZJ, ZK, data=data)
    e2 = cde_by_conditioning(scm, S, A, ZJ, ZK, data=data)
    assert e1 == e2
    with pytest.raises(ValueError):
        cde_by_conditioning(scm, S, A, ZJ, ZK, data=data, method="nope")
    with pytest.raises(ValueError):
        cde_by_conditioning(scm, S, A, ZJ, ZK)  # neither data nor (n, rng)


@pytest.mark.parametrize("confounded", [False, True])
def test_draw_causal_graph(confounded):
    fig = draw_causal_graph(confounded=confounded)
    assert isinstance(fig, Figure)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"$Z$", "$S_t$", "$A_t$", "$S_{t+1}$"} <= texts
    assert ("$U$" in texts) == confounded
    plt.close(fig)
    # Drawing into a given axes returns that axes' figure.
    fig2, ax = plt.subplots()
    assert draw_causal_graph(ax=ax, show_history=False, highlight_direct=False) is fig2
    plt.close(fig2)


def test_total_effect_includes_the_mediators(rng):
    scm = TransitionSCM(confounded=True)
    n = 50_000
    out_j = scm.sample(n, rng, do={"Z": ZJ})["S_next"]
    out_k = scm.sample(n, rng, do={"Z": ZK})["S_next"]
    se = np.sqrt(out_j.var(ddof=1) / n + out_k.var(ddof=1) / n)
    total = total_effect_closed_form(scm, ZJ, ZK)
    assert abs(out_j.mean() - out_k.mean() - total) < K_SE * se
    # In the default SCM, the indirect path through S_t amplifies the direct effect.
    assert total > cde_closed_form(scm, 0.0, 0.0, ZJ, ZK) + 0.5


def test_mean_next_state_and_torch_mean_fn():
    torch = pytest.importorskip("torch")
    scm = TransitionSCM()
    s, a, z = np.array([0.0, 1.0]), np.array([0.5, -1.0]), np.array([1.0, 2.0])
    mean = scm.mean_next_state(s, a, z)
    expected = scm.next_s * s + scm.next_a * a + scm.next_z * z + scm.next_sz * s * z
    np.testing.assert_allclose(mean, expected)
    # The mean is the interventional expectation: a large do() sample agrees with it.
    out = scm.sample(40_000, np.random.default_rng(0), do={"S": 1.0, "A": -1.0, "Z": 2.0})
    assert out["S_next"].mean() == pytest.approx(mean[1], abs=K_SE * scm.next_noise / 200)
    fn = scm.as_mean_fn()
    t = fn(*(torch.tensor(v[:, None], dtype=torch.float32) for v in (s, a, z)))
    assert t.shape == (2, 1) and t.dtype == torch.float32
    np.testing.assert_allclose(t[:, 0].numpy(), expected, rtol=1e-6)
