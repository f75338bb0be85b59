"""The balanced measurement protocol: measures that do not flip, Holm's correction, the
estimator, balanced held-out data, provenance and `ria verify`."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ria_core.analysis.clustering import kmeans_solutions, knn_accuracy, silhouette
from ria_core.analysis.contexts import grid_settings, measurement_settings
from ria_core.envs import get_family
from ria_core.experiment.cli import main
from ria_core.experiment.evaluation import balanced_heldout_data, error_summary
from ria_core.experiment.report import Pair, paired_comparisons
from ria_core.experiment.results import (
    converged,
    holm_adjusted,
    holm_levels,
    load_estimates,
    t_interval,
    t_p_value,
)
from ria_core.experiment.training import train
from ria_core.method.config import Config
from ria_core.method.rollout import HELDOUT_SEEDS


# ---------------------------------------------------------------------- Holm and the t test
def test_holm_by_hand():
    # Sorted: 0.01 (tested at 0.05/3: rejected), 0.03 (at 0.05/2 = 0.025: not), so 0.04 keeps
    # the second step's level.
    p = [0.01, 0.04, 0.03]
    levels = holm_levels(p, alpha=0.05)
    assert levels == pytest.approx([1 - 0.05 / 3, 0.975, 0.975])
    assert holm_adjusted(p) == pytest.approx([0.03, 0.06, 0.06])
    assert np.isnan(holm_levels([np.nan, 0.01])[0]) and holm_levels([np.nan, 0.01])[1] == 0.95


def test_holm_levels_give_holm_verdicts():
    """Reading each t interval at its Holm level rejects exactly what Holm rejects."""
    rng = np.random.default_rng(3)
    samples = [rng.normal(mu, 1, size=6) for mu in (0.0, 0.4, 1.2, 2.0, 0.1, 3.0)]
    p = np.array([t_p_value(x) for x in samples])
    levels = holm_levels(p)
    adjusted = holm_adjusted(p)
    for x, level, adj in zip(samples, levels, adjusted, strict=True):
        low, high = t_interval(x, level)
        assert (low > 0 or high < 0) == (adj <= 0.05 + 1e-12)


def test_t_p_value_is_dual_to_the_interval():
    x = np.array([0.3, 0.1, 0.5, -0.05, 0.2])
    p = t_p_value(x)
    low, _ = t_interval(x, 1 - p * 0.999)
    assert low < 0  # just wider than the boundary level: contains 0
    low, _ = t_interval(x, 1 - p * 1.001)
    assert low > 0


# ---------------------------------------------------------------------- measures of contexts
def test_knn_accuracy_leaves_the_own_trajectory_out():
    # Two settings, two trajectories each. Each context's own trajectory sits on top of it;
    # the other trajectory of its setting is far, the other setting's trajectories farther.
    Z = np.array([[0.0], [0.01], [1.0], [1.01], [10.0], [10.01], [11.0], [11.01]])
    labels = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    groups = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    assert knn_accuracy(Z, labels, groups, k=1) == 1.0
    # Settings interleaved across trajectories: the nearest other trajectory is of the other
    # setting, so a 1-NN vote is always wrong although each trajectory is tight.
    labels = np.array([0, 0, 1, 1, 0, 0, 1, 1])
    Z = np.array([[0.0], [0.01], [1.0], [1.01], [2.0], [2.01], [3.0], [3.01]])
    groups = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    assert knn_accuracy(Z, labels, groups, k=1) == 0.0


def test_kmeans_solutions_spread_brackets_the_best():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(6), 30)
    Z = rng.normal(size=(180, 3)) + labels[:, None] * 0.8
    out = kmeans_solutions(Z, labels, restarts=20)
    assert out["ari_min"] <= out["ari"] <= out["ari_max"]
    assert 1 <= out["near_ties"] <= 20
    assert out == kmeans_solutions(Z, labels, restarts=20)  # deterministic under its seed
    assert -1 <= silhouette(Z, labels) <= 1


def test_grid_covers_the_training_range():
    train = get_family("pendulum").settings("train")
    picked = [train[i] for i in grid_settings("pendulum", 3)]
    assert len(picked) == 9
    assert {s["mass"] for s in picked} == {0.75, 1.0, 1.25} == {s["length"] for s in picked}
    assert grid_settings("cripple_halfcheetah", 3) == [0, 1, 2, 3]  # one parameter: all
    cfg = Config.for_scale("smoke", measurement="balanced")
    assert measurement_settings(cfg)["test"] == list(range(16))


def test_balanced_heldout_data_scores_every_setting_equally():
    cfg = Config.for_scale("smoke", heldout_train_episodes=1, heldout_test_episodes=2)
    data = balanced_heldout_data(cfg, "test")
    ids, counts = np.unique(data.flat["env_id"], return_counts=True)
    assert list(ids) == list(range(16)) and len(set(counts)) == 1
    assert counts[0] == 2 * get_family("pendulum").episode_length
    errors = {
        "raw": np.arange(len(ids), dtype=float),
        "normalised": np.ones(len(ids)),
        "env_id": ids,
    }
    summary = error_summary(errors)
    assert summary["raw"]["worst_setting"] == 15 and summary["normalised"]["median"] == 1.0
    assert min(HELDOUT_SEEDS.values()) > 1000 * 1_000_000  # far from training's seed * 1000 + it


# ---------------------------------------------------------------------- the estimator
def test_converged_by_hand():
    steps = np.array([0, 100, 200, 300, 400, 500])
    assert converged(steps, np.array([0, 1, 2, 3, 0.98, 1.0]))  # 1.0 vs 0.98 at 400 = 80%
    assert not converged(steps, np.array([0, 1, 2, 3, 0.9, 1.0]))
    assert converged(steps, np.full(6, np.nan)) is None


def _fake_run(root, method, seed, curve, digest="a", collect="random"):
    run = root / "pendulum" / method / f"seed{seed}"
    run.mkdir(parents=True)
    metrics = {
        "env": "pendulum",
        "method": method,
        "seed": seed,
        "scale": "study",
        "test_return": None,
        "prediction_error": {"test": 1.0, "train": 1.0},
        "curve": curve,
        "provenance": {"commit": "abc", "clean": True, "data_digest": digest},
        "config": {"collect": collect, "measurement": "balanced"},
    }
    (run / "metrics.json").write_text(json.dumps(metrics))
    (run / "config.json").write_text("{}")


def test_estimate_is_the_mean_of_the_last_points(tmp_path):
    curve = [
        {"steps": float(s), "knn_train": v}
        for s, v in [(0, 0.1), (1, 0.5), (2, 0.6), (3, 0.7), (4, 0.8)]
    ]
    _fake_run(tmp_path, "ria", 0, curve)
    est = load_estimates(tmp_path)
    assert est.loc[0, "knn_train"] == pytest.approx(0.7)
    assert est.loc[0, "steps"] == 2.0
    assert load_estimates(tmp_path, read_at="final").loc[0, "knn_train"] == 0.8
    assert load_estimates(tmp_path, read_at=1).loc[0, "knn_train"] == 0.5


def test_report_flags_pairs_that_trained_on_different_data(tmp_path):
    for seed in range(3):
        curve = [{"steps": 1.0, "knn_train": 0.5 + 0.01 * seed}]
        _fake_run(tmp_path, "ria", seed, [dict(c, knn_train=c["knn_train"] + 0.1) for c in curve])
        _fake_run(tmp_path, "no_intervention", seed, curve, digest="b" if seed == 2 else "a")
    est = load_estimates(tmp_path)
    from ria_core.experiment.results import load_results

    digests = load_results(tmp_path)[["env", "method", "seed", "data_digest", "collect"]]
    table = paired_comparisons(
        est,
        "pendulum",
        pairs=(Pair("ria", "no_intervention", True),),
        metrics={"knn_train": ("knn_train", True)},
        digests=digests,
    )
    assert table.loc[0, "unpaired_seeds"] == (2,)
    assert table.loc[0, "mean_diff"] == pytest.approx(0.1)
    # The study's one call checks the same pairing, on every measure of MEASURED it has.
    from ria_core.experiment.report import measured_comparisons

    measured = measured_comparisons(
        est, load_results(tmp_path), "pendulum", pairs=(Pair("ria", "no_intervention", True),)
    )
    knn = measured[measured["metric"] == "knn_train"].iloc[0]
    assert knn["unpaired_seeds"] == (2,) and knn["mean_diff"] == pytest.approx(0.1)


# ---------------------------------------------------------------------- provenance, verify
def test_two_methods_of_one_seed_train_on_the_same_data():
    cfg = Config.for_scale("smoke", collect="random", seed=4)
    digests = {
        method: train(cfg.replace(method=method), progress=False).dataset.digest()
        for method in ("ria", "cadm")
    }
    assert digests["ria"] == digests["cadm"]
    other = train(cfg.replace(method="ria", seed=5), progress=False).dataset.digest()
    assert other != digests["ria"]


def test_sweep_stores_one_thread_whatever_the_jobs(tmp_path):
    args = ["sweep", "--scale", "smoke", "--methods", "pets", "--seeds", "0", "--jobs", "1"]
    assert main([*args, "--out", str(tmp_path), "--no-analyse"]) == 0
    stored = json.loads((tmp_path / "pendulum/pets/seed0/config.json").read_text())
    assert stored["threads"] == 1


def test_verify_reproduces_a_stored_run_and_catches_a_changed_one(tmp_path, capsys):
    out = tmp_path / "runs"
    sets = ["--measurement", "balanced", "--heldout-test-episodes", "1"]
    sets += ["--kmeans-restarts", "3", "--curve-points", "2", "--no-eval-returns"]
    args = ["sweep", "--scale", "smoke", "--methods", "ria", "--seeds", "0", "--out", str(out)]
    assert main(args + sets) == 0
    capsys.readouterr()
    assert main(["verify", str(out), "--sample", "1"]) == 0
    text = capsys.readouterr().out
    assert "figures of 1 runs reproduced bit for bit" in text
    done, total = (int(x) for x in text.splitlines()[-1].split(" figures")[0].split(" of "))
    assert done == total > 100
    metrics = out / "pendulum/ria/seed0/metrics.json"
    stored = json.loads(metrics.read_text())
    stored["prediction_error"]["test"] *= 1.5
    metrics.write_text(json.dumps(stored))
    record = tmp_path / "verify.json"
    assert main(["verify", str(out), "--sample", "1", "--record", str(record)]) == 1
    text = capsys.readouterr().out
    assert "metrics.json:prediction_error.test" in text and "differs by" in text
    found = json.loads(record.read_text())
    (run,) = found["runs"]
    assert run["run"] == "pendulum/ria/seed0" and run["same"] == run["figures"] - 1
    assert run["largest_rel_diff"] == pytest.approx(1 / 3)  # the stored figure was 1.5x
    changed = run["headline"]["metrics.json:prediction_error.test"]
    assert changed["stored"] == pytest.approx(1.5 * changed["rerun"])
    assert found["threads"] is None and found["processor"]


def test_a_verdict_that_rides_on_the_last_point_is_fragile(tmp_path):
    # ria leads clearly over the last three points on average, but at the final point the
    # lead is noise (+0.05, -0.05, +0.01): the estimate agrees, the final reading does not.
    for seed, final_lead in enumerate((0.05, -0.05, 0.01)):
        base = [{"steps": float(s), "knn_train": 0.5} for s in range(4)]
        lead = [0.3, 0.3, 0.3, final_lead]
        ria = [dict(p, knn_train=0.5 + d) for p, d in zip(base, lead, strict=True)]
        _fake_run(tmp_path, "ria", seed, ria)
        _fake_run(tmp_path, "no_intervention", seed, base)
    from ria_core.experiment.robustness import verdict_robustness

    table = verdict_robustness(tmp_path, "pendulum").set_index("metric")
    assert table.loc["knn_train", "estimate"] == "agrees"
    assert table.loc["knn_train", "final"] == "undecided"
    assert table.loc["knn_train", "neighbour"] == "agrees"
    assert bool(table.loc["knn_train", "fragile"])


def test_the_stored_robustness_table_knows_which_runs_it_read(tmp_path):
    from ria_core.experiment.robustness import load_robustness, write_robustness

    base = [{"steps": float(s), "knn_train": 0.5} for s in range(4)]
    for seed in range(3):
        _fake_run(tmp_path, "ria", seed, [dict(p, knn_train=0.8 + 0.01 * seed) for p in base])
        _fake_run(tmp_path, "no_intervention", seed, base)
    table, path = write_robustness(tmp_path, "pendulum")
    assert path == tmp_path / "pendulum" / "robustness.json"
    read = load_robustness(tmp_path, "pendulum")
    pd.testing.assert_frame_equal(read, table, check_dtype=False)
    # A run added after the table was written: the table no longer describes the folder.
    _fake_run(tmp_path, "ria", 3, base)
    with pytest.raises(ValueError, match=r"1 new, 0 gone.*--robustness` again"):
        load_robustness(tmp_path, "pendulum")


def test_rerun_drift_pairs_each_rerun_with_its_original(tmp_path):
    from ria_core.experiment.robustness import rerun_drift

    original, rerun = tmp_path / "original", tmp_path / "rerun"
    for seed in range(2):
        _fake_run(original, "ria", seed, [{"steps": 1.0, "knn_train": 0.5 + 0.1 * seed}])
    _fake_run(rerun, "ria", 1, [{"steps": 1.0, "knn_train": 0.625}])  # seed 1 only
    drift = rerun_drift(original, rerun).set_index("metric")
    assert list(drift["seed"].unique()) == [1]  # seed 0 has no rerun
    assert drift.loc["knn_train", "original"] == pytest.approx(0.6)
    assert drift.loc["knn_train", "drift"] == pytest.approx(0.025)
