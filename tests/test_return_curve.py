"""The return curve (the paper's Figure 4 for one run): the test return after every iteration
of Algorithm 1, recorded without changing the training, its last point the final evaluation."""

import json

import pytest

from ria_core import Config
from ria_core.experiment.runs import run

SMOKE = {"iterations": 3, "eval_settings": 2, "eval_episodes_per_setting": 1}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("returns")
    out = {}
    for curve in (False, True, "subset", "sparse"):
        extra = {"return_curve": bool(curve)}
        if curve in ("subset", "sparse"):
            extra["curve_settings"] = 1
        if curve == "sparse":
            extra["curve_every"] = 2
        cfg = Config.for_scale("smoke", method="ria", seed=3, **extra, **SMOKE)
        metrics = run(cfg, root / f"curve{curve}", progress=False)
        out[curve] = (metrics, root / f"curve{curve}")
    return out


def test_every_iteration_has_a_test_return_and_the_last_is_the_final_evaluation(runs):
    metrics, folder = runs[True]
    rows = json.loads((folder / "train.json").read_text())["iterations"]
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    assert all(r["test_return"]["episodes"] == 2 and r["return_seconds"] > 0 for r in rows)
    curve = metrics["return_curve"]
    assert [p["iteration"] for p in curve] == [0, 1, 2]
    assert [p["test_return"] for p in curve] == [r["test_return"]["mean"] for r in rows]
    stored = json.loads((folder / "metrics.json").read_text())
    assert stored["test_return"] == rows[-1]["test_return"]
    # Written after every iteration too, so a run stopped half-way keeps its curve so far.
    assert json.loads((folder / "iterations.json").read_text()) == rows
    # More data after every iteration: the curve's x axis.
    assert curve[0]["transitions"] < curve[1]["transitions"] < curve[2]["transitions"]


def test_the_curve_does_not_change_the_training_or_the_final_return(runs):
    (plain, plain_dir), (curved, curved_dir) = runs[False], runs[True]
    assert "return_curve" not in plain
    assert (plain_dir / "losses.csv").read_text() == (curved_dir / "losses.csv").read_text()
    # The same model, planning from the same seed: the same final evaluation, planned once.
    assert plain["test_return"] == curved["test_return"]
    assert plain["prediction_error"] == curved["prediction_error"]


def test_a_curve_on_fewer_settings_plans_its_own_points_and_the_final_evaluation(runs):
    (plain, plain_dir), (subset, subset_dir) = runs[False], runs["subset"]
    rows = json.loads((subset_dir / "train.json").read_text())["iterations"]
    # One setting at every point, always the same one; the final evaluation on both settings.
    assert all(r["test_return"]["episodes"] == 1 for r in rows)
    assert len({tuple(r["test_return"]["per_setting"]) for r in rows}) == 1
    assert [p["settings"] for p in subset["return_curve"]] == [1, 1, 1]
    assert subset["test_return"]["episodes"] == 2
    assert subset["test_return"] == plain["test_return"]  # the same model, the same protocol
    assert (plain_dir / "losses.csv").read_text() == (subset_dir / "losses.csv").read_text()


def test_a_sparse_curve_plans_every_kth_iteration_and_reads_the_last_from_the_final(runs):
    (plain, plain_dir), (sparse, sparse_dir) = runs[False], runs["sparse"]
    rows = json.loads((sparse_dir / "train.json").read_text())["iterations"]
    # Iterations 0, 1, 2 with curve_every=2: planned after 0 only (2 is the last).
    assert ["test_return" in r for r in rows] == [True, False, False]
    curve = sparse["return_curve"]
    assert [p["iteration"] for p in curve] == [0, 2]
    assert [p.get("from_final_evaluation", False) for p in curve] == [False, True]
    # The last point: the final evaluation's return in the curve's one setting.
    (setting,) = map(int, rows[0]["test_return"]["per_setting"])
    assert curve[1]["test_return"] == sparse["test_return"]["per_setting"][setting]
    assert curve[1]["settings"] == 1 and curve[1]["test_return_std"] == 0.0
    assert curve[1]["transitions"] == rows[-1]["transitions"]
    assert sparse["test_return"] == plain["test_return"]
    assert (plain_dir / "losses.csv").read_text() == (sparse_dir / "losses.csv").read_text()


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"curve_settings": 2}, "curve_settings=2 needs return_curve=True"),
        ({"curve_settings": 0, "return_curve": True}, "curve_settings must be >= 1 or None"),
        ({"curve_every": 2}, "curve_every=2 needs return_curve=True"),
        ({"curve_every": 0, "return_curve": True}, "curve_every must be >= 1, got 0"),
    ],
)
def test_the_curve_knobs_are_checked(overrides, message):
    with pytest.raises(ValueError, match=message):
        Config.for_scale("smoke", **overrides)


def test_a_return_curve_needs_returns():
    with pytest.raises(ValueError, match="return_curve=True needs eval_returns=True"):
        Config.for_scale("smoke", return_curve=True, eval_returns=False)


def test_the_projected_cost_counts_each_phase_as_often_as_a_run_does_it():
    from ria_core.experiment.evaluation import planned_curve_points, projected_run_seconds

    phases = {
        "train": 1.0,
        "MPC collection": 10.0,
        "curve point": 100.0,
        "final evaluation": 1000.0,
        "analysis": 10000.0,
    }
    # 5 iterations: 5 trainings, 4 MPC collections (iteration 0 is random), curve points after
    # iterations 0 and 2 only (curve_every=2), one final evaluation and analysis.
    sparse = Config.for_scale("returns")
    assert (sparse.iterations, sparse.curve_every) == (5, 2)
    assert planned_curve_points(sparse) == 2
    assert projected_run_seconds(phases, sparse) == 5 + 40 + 200 + 1000 + 10000
    every = sparse.replace(curve_every=1)
    assert planned_curve_points(every) == 5
    assert projected_run_seconds(phases, every) == 5 + 40 + 500 + 11000
    none = sparse.replace(return_curve=False, curve_settings=None, curve_every=1)
    assert planned_curve_points(none) == 0
