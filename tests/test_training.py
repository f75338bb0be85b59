"""End-to-end runs of Algorithm 1 at the smallest scale that still means something."""

import math

import numpy as np
import pytest
import torch

from ria_core import Config, load_run, train
from ria_core.method.methods import METHODS
from ria_core.method.objective import compute_losses


def _cfg(method, **kw):
    base = dict(
        method=method,
        iterations=1,
        episodes_per_iteration=4,
        collect="random",
        epochs_per_iteration=6,
        max_steps_per_epoch=8,
    )
    base.update(kw)
    return Config.for_scale("smoke", **base)


@pytest.mark.parametrize("method", list(METHODS))
def test_each_method_trains_and_nll_falls(method):
    result = train(_cfg(method), progress=False)
    first, last = result.losses[0], result.losses[-1]
    assert last["nll"] < first["nll"], (first, last)
    assert all(math.isfinite(row["total"]) for row in result.losses)
    spec = METHODS[method]
    assert (first["relation"] != 0) == (spec.relation != "none")
    assert (first["dist"] != 0) == (spec.dist != "none")
    assert (first["backward"] != 0) == spec.backward


def test_same_seed_same_losses_and_checkpoint_reload(tmp_path):
    cfg = _cfg("ria", epochs_per_iteration=2)
    a = train(cfg, run_dir=tmp_path / "a", progress=False)
    b = train(cfg, progress=False)
    assert [r["total"] for r in a.losses] == [r["total"] for r in b.losses]
    for name in ("config.json", "losses.csv", "model.pt", "data.npz", "train.json"):
        assert (tmp_path / "a" / name).exists(), name
    again = load_run(tmp_path / "a")
    assert again.config == cfg
    batch = a.dataset.batch(np.arange(64))
    with torch.no_grad():
        z1 = a.model.encode(batch.history)
        z2 = again.model.encode(batch.history)
        m1, v1 = a.model(batch.obs, batch.act, z1)
        m2, v2 = again.model(batch.obs, batch.act, z2)
    assert torch.equal(z1, z2) and torch.equal(m1, m2) and torch.equal(v1, v2)
    assert [r["total"] for r in again.losses] == pytest.approx([r["total"] for r in a.losses])


def test_mpc_collection_iteration_runs():
    cfg = Config.for_scale("smoke", iterations=2, episodes_per_iteration=2, collect="mpc")
    result = train(cfg, progress=False)
    assert len(result.dataset.trajectories) == 4
    assert len(result.iterations) == 2


def test_nan_loss_names_iteration_and_term(monkeypatch):
    import ria_core.experiment.training as tr

    real = tr.compute_losses

    def poisoned(*args, **kwargs):
        terms = real(*args, **kwargs)
        terms["dist"] = terms["dist"] * float("nan")
        return terms

    monkeypatch.setattr(tr, "compute_losses", poisoned)
    with pytest.raises(FloatingPointError, match=r"iteration 0, epoch 0, step 0: loss term 'dist'"):
        train(_cfg("ria"), progress=False)


def test_relation_loss_uses_intervention_weights():
    """For ria the relation term differs from the no-intervention one on the same batch."""
    cfg = _cfg("ria")
    result = train(cfg.replace(epochs_per_iteration=1), progress=False)
    batch = result.dataset.batch(np.arange(0, 800, 25))
    with torch.no_grad():
        ria = compute_losses(result.model, batch, METHODS["ria"], cfg)
        plain = compute_losses(result.model, batch, METHODS["no_intervention"], cfg)
    assert not torch.isclose(ria["relation"], plain["relation"])
    assert torch.isclose(ria["nll"], plain["nll"])


def test_checkpoint_from_another_family_is_refused(tmp_path):
    import json

    cfg = _cfg("pets", epochs_per_iteration=1)
    train(cfg, run_dir=tmp_path / "run", progress=False)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    config["env"] = "hopper"
    (tmp_path / "run" / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match="trained on another family"):
        load_run(tmp_path / "run")


def test_ria_backward_weights_average_forward_and_backward_acde():
    """ria_backward: w = exp(-norm(0.5 (d_fwd + d_bwd)) / beta), checked against a hand build."""
    from ria_core.method.intervention import pairwise_l1, similarity_weights
    from ria_core.method.losses import relation_loss

    cfg = _cfg("ria_backward", acde_states=None, acde_members=None)
    result = train(cfg.replace(epochs_per_iteration=1), progress=False)
    model, spec = result.model, METHODS["ria_backward"]
    batch = result.dataset.batch(np.arange(0, 800, 25))
    with torch.no_grad():
        terms = compute_losses(model, batch, spec, cfg)
        z = model.encode(batch.history)
        d_fwd = pairwise_l1(model.pairwise_mean(batch.obs, batch.act, z)).mean(dim=0)
        d_bwd = pairwise_l1(model.backward_pairwise_mean(batch.next_obs, batch.act, z)).mean(0)
        w = similarity_weights(0.5 * (d_fwd + d_bwd), cfg.beta)
        expected = relation_loss(model.head.pairwise_logits(z), batch.same_trajectory(), w)
        forward_only = relation_loss(
            model.head.pairwise_logits(z), batch.same_trajectory(), similarity_weights(d_fwd)
        )
    assert torch.allclose(terms["relation"], expected, rtol=1e-5)
    assert not torch.isclose(terms["relation"], forward_only)
    assert "backward" in terms and torch.isfinite(terms["backward"])


def test_backward_in_weights_needs_a_backward_model():
    from ria_core.method.methods import MethodSpec

    with pytest.raises(ValueError, match="backward_in_weights needs"):
        MethodSpec("x", "x", True, None, "intervention", "trajectory", backward_in_weights=True)


@pytest.mark.parametrize("method", ["ria", "true_label"])
def test_dist_loss_and_weights_match_the_full_acde_matrix(method):
    """The trainer splits the ACDE (no-gradient B x B matrix for w, gradient only at the dist
    loss's pairs); loss values and gradients equal the direct eq. 5 -> eq. 6 computation."""
    from ria_core.method.intervention import pairwise_l1, similarity_weights
    from ria_core.method.losses import dist_loss, relation_loss

    cfg = _cfg(method, acde_states=None, acde_members=None)
    result = train(cfg.replace(epochs_per_iteration=1), progress=False)
    model, spec = result.model, METHODS[method]
    batch = result.dataset.batch(np.arange(0, 800, 25))
    params = [p for p in model.parameters() if p.requires_grad]

    terms = compute_losses(model, batch, spec, cfg)
    fast = torch.autograd.grad(terms["dist"] + terms["relation"], params, allow_unused=True)

    z = model.encode(batch.history)
    d = pairwise_l1(model.pairwise_mean(batch.obs, batch.act, z)).mean(dim=0)
    logits = model.head.pairwise_logits(z)
    if method == "ria":
        same = batch.same_trajectory()
        relation = relation_loss(logits, same, similarity_weights(d.detach(), cfg.beta))
    else:
        same = batch.same_environment()
        relation = relation_loss(logits, same)
    dist = dist_loss(d, same)
    slow = torch.autograd.grad(dist + relation, params, allow_unused=True)
    torch.testing.assert_close(terms["dist"], dist, rtol=1e-5, atol=1e-7)
    torch.testing.assert_close(terms["relation"], relation, rtol=1e-5, atol=1e-7)
    for g_fast, g_slow in zip(fast, slow, strict=True):
        if g_slow is None:
            assert g_fast is None or torch.all(g_fast == 0)
        else:
            torch.testing.assert_close(g_fast, g_slow, rtol=1e-4, atol=1e-6)


def test_acde_all_is_logged_as_a_diagnostic_outside_the_total():
    result = train(_cfg("ria", epochs_per_iteration=2), progress=False)
    for row in result.losses:
        assert row["acde_all"] > 0
        parts = row["nll"] + row["reg"] + row["relation"] + row["dist"]
        assert row["total"] == pytest.approx(parts, rel=1e-5)  # acde_all is not in it
    assert all(r["acde_all"] == 0 for r in train(_cfg("pets"), progress=False).losses)
