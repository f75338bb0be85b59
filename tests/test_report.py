"""`ria report`: tables, intervals, verdicts and curves from hand-written results."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ria_core.experiment.cli import main
from ria_core.experiment.report import (
    as_text,
    format_report,
    paired_comparisons,
    plot_curves,
    prediction_table,
    study_clustering_table,
    verdict,
)
from ria_core.experiment.results import (
    bootstrap_ci,
    load_curves,
    load_results,
    null_exclusion_rate,
    t_interval,
)

STUDY_RESULTS = Path(__file__).resolve().parents[1] / "results" / "study"


def _scores(ari: float) -> dict[str, float]:
    # The other scores are tied to the ARI so each one's mean is easy to compute by hand.
    return {
        "homogeneity": ari + 0.1,
        "completeness": ari + 0.2,
        "v_measure": ari + 0.3,
        "ari": ari,
        "ami": ari + 0.4,
    }


def _splits(train: float, test: float) -> dict[str, float]:
    return {"train": train, "test": test, "both": (train + test) / 2}


def _write_run(
    folder: Path,
    method: str,
    seed: int,
    *,
    test: float = 0.1,
    train: float = 0.01,
    ari: dict[str, float] | None = None,
    curve: list[dict[str, float]] | None = None,
    env: str = "pendulum",
) -> None:
    """A run folder with its metrics.json and, when ``ari`` (split -> ARI) is given, its
    analysis.json; ``curve=None`` leaves the key out, as in runs from before curves."""
    d = folder / env / method / f"seed{seed}"
    d.mkdir(parents=True)
    metrics = {
        "env": env,
        "method": method,
        "seed": seed,
        "scale": "smoke",
        "test_return": None,
        "prediction_error": {"test": test, "train": train},
        "config": {},
    }
    if curve is not None:
        metrics["curve"] = curve
    (d / "metrics.json").write_text(json.dumps(metrics))
    if ari is not None:
        analysis = {
            "clustering": {split: _scores(value) for split, value in ari.items()},
            "head_auroc": None,
            "w_auroc": 0.5,
        }
        (d / "analysis.json").write_text(json.dumps(analysis))


def _curve(method_offset: float, with_ari: bool = True) -> list[dict[str, float]]:
    return [
        {
            "steps": steps,
            "ari_train": (0.1 * i + method_offset) if with_ari else math.nan,
            "ari_test": 0.0,
            "ari_both": 0.0,
            "pred_error_train": 0.01 / (i + 1),
            "pred_error_test": 0.1 / (i + 1),
        }
        for i, steps in enumerate((0, 100, 200))
    ]


def test_clustering_table_mean_std_and_paper(tmp_path):
    _write_run(tmp_path, "ria", 0, ari={"train": 0.2, "test": 0.5, "both": 0.3})
    _write_run(tmp_path, "ria", 1, ari={"train": 0.6, "test": 0.5, "both": 0.5})
    _write_run(tmp_path, "true_label", 0, ari={"train": 0.9, "test": 0.9, "both": 0.9})
    _write_run(tmp_path, "pets", 0)
    df = load_results(tmp_path)

    train = study_clustering_table(df, "pendulum", "train")
    assert list(train.index) == ["ria", "true_label"]  # pets learns no context
    assert train.loc["ria", "seeds"] == 2
    assert train.loc["ria", "ari_mean"] == pytest.approx(0.4)
    assert train.loc["ria", "ari_std"] == pytest.approx(0.2)  # ddof=0
    assert train.loc["ria", "ami_mean"] == pytest.approx(0.8)
    assert train.loc["ria", "ari_paper"] == pytest.approx(0.937)
    assert math.isnan(train.loc["true_label", "ari_paper"])  # not in the paper's tables

    test = study_clustering_table(df, "pendulum", "test")
    assert test.loc["ria", "ari_mean"] == pytest.approx(0.5)
    assert test.loc["ria", "ari_std"] == pytest.approx(0.0)
    both = study_clustering_table(df, "pendulum", "both")
    assert both.loc["ria", "v_measure_mean"] == pytest.approx(0.7)
    assert both.loc["ria", "v_measure_std"] == pytest.approx(0.1)

    text = as_text(train)
    assert list(text.index) == ["ria", "  paper", "true_label"]
    assert text.loc["ria", "ari"] == "0.400 ± 0.200"
    assert text.iloc[1]["ari"] == "0.937"

    with pytest.raises(ValueError, match="unknown split 'pooled'"):
        study_clustering_table(df, "pendulum", "pooled")


def test_prediction_table_mean_std_and_paper(tmp_path):
    _write_run(tmp_path, "ria", 0, test=0.1, train=0.01)
    _write_run(tmp_path, "ria", 1, test=0.3, train=0.03)
    _write_run(tmp_path, "pets", 0, test=0.5, train=0.05)
    table = prediction_table(load_results(tmp_path), "pendulum")
    assert list(table.index) == ["ria", "pets"]
    assert table.loc["ria", "test_mean"] == pytest.approx(0.2)
    assert table.loc["ria", "test_std"] == pytest.approx(0.1)
    assert table.loc["ria", "train_mean"] == pytest.approx(0.02)
    assert table.loc["ria", "train_std"] == pytest.approx(0.01)
    assert table.loc["ria", "test_paper"] == pytest.approx(0.003)
    assert math.isnan(table.loc["ria", "train_paper"])  # the paper has no training error
    assert math.isnan(table.loc["pets", "test_paper"])
    assert prediction_table(load_results(tmp_path), "hopper").empty


def test_bootstrap_ci_on_known_inputs():
    assert bootstrap_ci([0.25, 0.25, 0.25]) == (0.25, 0.25)
    values = [0.1, -0.2, 0.5, 0.3]
    low, high = bootstrap_ci(values)
    assert bootstrap_ci(values) == (low, high)  # deterministic under its seed
    assert min(values) <= low <= np.mean(values) <= high <= max(values)
    # With three values the extreme resamples (each 1/27) pass the 2.5% quantiles.
    assert bootstrap_ci([0.1, 0.2, 0.6]) == pytest.approx((0.1, 0.6))
    assert all(math.isnan(x) for x in bootstrap_ci([]))


@pytest.mark.parametrize(
    ("low", "high", "higher_is_better", "paper_ranks", "expected"),
    [
        (0.1, 0.3, True, True, "agrees"),
        (-0.3, -0.1, True, True, "contradicts"),
        (-0.1, 0.2, True, True, "undecided"),
        # Errors are lower-is-better: a negative difference favours the first method.
        (-0.3, -0.1, False, True, "agrees"),
        (0.1, 0.3, False, True, "contradicts"),
        (-0.1, 0.2, False, True, "undecided"),
        (0.1, 0.3, True, False, "first better"),
        (0.1, 0.3, False, False, "second better"),
        (0.0, 0.0, True, False, "undecided"),
        (math.nan, math.nan, True, True, "undecided"),
    ],
)
def test_verdict(low, high, higher_is_better, paper_ranks, expected):
    assert verdict(low, high, higher_is_better, paper_ranks) == expected


def test_paired_comparisons_verdicts_and_skipped_pairs(tmp_path):
    # ria beats no_intervention on training-settings ARI on every seed (agrees), has a higher
    # test error on every seed (contradicts: error is lower-is-better) and mixed test ARI.
    for seed, (gain, test_ari) in enumerate([(0.19, 0.1), (0.2, -0.1), (0.21, 0.05)]):
        _write_run(tmp_path, "no_intervention", seed, test=0.1, ari=_splits(0.3, 0.3))
        _write_run(tmp_path, "ria", seed, test=0.1 + gain, ari=_splits(0.3 + gain, 0.3 + test_ari))
        _write_run(tmp_path, "ria_symmetric", seed, test=0.05, ari=_splits(0.3 + gain, 0.0))
    _write_run(tmp_path, "no_intervention", 7, test=9.0, ari=_splits(0.0, 0.0))  # unpaired seed
    table = paired_comparisons(load_results(tmp_path), "pendulum")

    pairs = set(zip(table["method"], table["baseline"], strict=True))
    assert pairs == {("ria", "no_intervention"), ("ria_symmetric", "ria")}  # no cadm, tmcl...
    rows = table.set_index(["method", "baseline", "metric"])
    ours = rows.loc[("ria", "no_intervention")]
    assert ours.loc["ari_train", "n_seeds"] == 3
    assert ours.loc["ari_train", "seeds"] == (0, 1, 2)
    assert ours.loc["ari_train", "differences"] == pytest.approx((0.19, 0.2, 0.21))
    assert ours.loc["ari_train", "mean_diff"] == pytest.approx(0.2)
    # Student's t: 0.2 ± t(0.975, 2 dof) * s / sqrt(3), s = 0.01, t = 4.3027 (from a table).
    half = 4.3027 * 0.01 / math.sqrt(3)
    assert (ours.loc["ari_train", "ci_low"], ours.loc["ari_train", "ci_high"]) == pytest.approx(
        (0.2 - half, 0.2 + half), abs=1e-5
    )
    assert ours.loc["ari_train", "verdict_raw"] == "agrees"
    assert ours.loc["ari_test", "verdict_raw"] == "undecided"
    assert ours.loc["pred_error_test", "verdict_raw"] == "contradicts"
    assert ours.loc["pred_error_train", "verdict_raw"] == "undecided"  # all differences are 0
    symmetric = rows.loc[("ria_symmetric", "ria")]
    assert symmetric.loc["pred_error_test", "verdict_raw"] == "first better"
    assert symmetric.loc["ari_test", "verdict_raw"] == "second better"
    assert symmetric.loc["ari_train", "verdict_raw"] == "undecided"
    # Holm over the paper-ranked rows (5 with a p-value): the two leads of 0.2 ± 0.01 have
    # the smallest p-values and are tested at 0.05/5 and 0.05/4; their wider intervals still
    # exclude 0, so their verdicts stand.
    ranked = rows.loc[("ria", "no_intervention")]
    p = ranked["p_value"].astype(float)
    assert p.notna().sum() == 5
    levels = sorted(ranked.loc[["ari_train", "pred_error_test"], "level_corrected"])
    assert levels == pytest.approx([1 - 0.05 / 4, 1 - 0.05 / 5])
    assert ranked.loc["ari_train", "ci_low_corrected"] < ranked.loc["ari_train", "ci_low"]
    assert ranked.loc["ari_train", "verdict"] == "agrees"
    assert ranked.loc["pred_error_test", "verdict"] == "contradicts"
    raw = paired_comparisons(load_results(tmp_path), "pendulum", correction="none")
    assert list(raw["verdict"]) == list(raw["verdict_raw"])


def test_bootstrap_intervals_on_request_and_unknown_interval_refused(tmp_path):
    for seed, gain in enumerate([0.1, 0.2, 0.3]):
        _write_run(tmp_path, "no_intervention", seed, ari=_splits(0.3, 0.3))
        _write_run(tmp_path, "ria", seed, ari=_splits(0.3 + gain, 0.3))
    df = load_results(tmp_path)
    rows = paired_comparisons(df, "pendulum", interval="bootstrap").set_index("metric")
    # Three values: the percentile bootstrap interval is their range, and it excludes 0...
    assert (rows.loc["ari_train", "ci_low"], rows.loc["ari_train", "ci_high"]) == pytest.approx(
        (0.1, 0.3)
    )
    assert rows.loc["ari_train", "verdict"] == "agrees"
    # ...where Student's t, 0.2 ± 4.3027 * 0.1 / sqrt(3), does not.
    t_rows = paired_comparisons(df, "pendulum").set_index("metric")
    assert t_rows.loc["ari_train", "ci_low"] == pytest.approx(0.2 - 4.3027 * 0.1 / 3**0.5, abs=1e-4)
    assert t_rows.loc["ari_train", "verdict"] == "undecided"
    with pytest.raises(ValueError, match="unknown interval 'wald'; allowed: t, bootstrap"):
        paired_comparisons(df, "pendulum", interval="wald")


def test_t_interval_on_known_inputs():
    # mean 2, s = 1, t(0.975, 2 dof) = 4.3027: 2 ± 4.3027 / sqrt(3).
    assert t_interval([1.0, 2.0, 3.0]) == pytest.approx((2 - 2.48418, 2 + 2.48418), abs=1e-4)
    # 90%: t(0.95, 4 dof) = 2.1318; mean 0, s = sqrt(2.5).
    low, high = t_interval([-2.0, -1.0, 0.0, 1.0, 2.0], level=0.9)
    assert (low, high) == pytest.approx(
        (-2.1318 * math.sqrt(2.5 / 5), 2.1318 * math.sqrt(0.5)), 1e-4
    )
    assert t_interval([0.25, 0.25, 0.25]) == (0.25, 0.25)
    assert all(math.isnan(x) for x in t_interval([0.3]))


def test_null_exclusion_rate_t_is_calibrated_and_bootstrap_is_not():
    # Two identical methods: a 95% interval should call a difference about 5% of the time.
    t_rate = null_exclusion_rate(t_interval, n=3, trials=4000, seed=1)
    assert 0.04 < t_rate < 0.06, t_rate
    boot = null_exclusion_rate(lambda d: bootstrap_ci(d, n_resamples=1000), n=3, trials=2000)
    assert boot > 0.2, boot  # the range of 3 values excludes 0 with probability 1/4
    assert null_exclusion_rate(t_interval, n=3, trials=500, seed=1) == null_exclusion_rate(
        t_interval, n=3, trials=500, seed=1
    )


def test_one_shared_seed_gives_no_verdict(tmp_path):
    _write_run(tmp_path, "ria", 0, ari=_splits(0.9, 0.9))
    _write_run(tmp_path, "tmcl", 0, ari=_splits(0.1, 0.1))
    table = paired_comparisons(load_results(tmp_path), "pendulum")
    assert set(table["n_seeds"]) == {1}
    assert set(table["verdict"]) == {"undecided"}


def test_cli_report_prints_tables_and_writes_curves(tmp_path, capsys):
    for seed in (0, 1):
        ari = _splits(0.5, 0.4)
        _write_run(tmp_path, "ria", seed, test=0.1, ari=ari, curve=_curve(0.2 + 0.1 * seed))
        ari = _splits(0.2, 0.1)
        _write_run(tmp_path, "tmcl", seed, test=0.2, ari=ari, curve=_curve(0.0))
        _write_run(tmp_path, "pets", seed, test=0.3, curve=_curve(0.0, with_ari=False))
    _write_run(tmp_path, "ria", 0, env="hopper", ari=_splits(0.1, 0.1))  # an old run, no curve

    assert main(["report", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for text in (
        "=== pendulum: 6 runs",
        "=== hopper: 1 run,",
        "does not state which settings it clustered",
        "Clustering, training settings only",
        "Clustering, test settings only",
        "Clustering, training and test settings pooled",
        "0.500 ± 0.000",
        "  paper",
        "One-step prediction error",
        "agrees",
        "(no compared pair has both its methods here)",
    ):
        assert text in out
    assert "Student-t interval" in " ".join(out.split())  # the notes are wrapped
    assert main(["report", str(tmp_path), "--interval", "bootstrap"]) == 0
    assert "percentile bootstrap interval" in " ".join(capsys.readouterr().out.split())
    curves = tmp_path / "pendulum" / "curves.png"
    assert curves.stat().st_size > 0
    assert f"wrote {curves}" in out
    assert not (tmp_path / "hopper" / "curves.png").exists()


def test_plot_curves_panels(tmp_path):
    _write_run(tmp_path, "ria", 0, curve=_curve(0.2))
    _write_run(tmp_path, "pets", 0, curve=_curve(0.0, with_ari=False))
    _write_run(tmp_path, "tmcl", 0, curve=[])  # curve_points=0
    assert len(load_curves(tmp_path)) == 6
    fig = plot_curves(tmp_path, "pendulum")
    ari_ax, err_ax = fig.axes
    assert err_ax.get_yscale() == "log"
    assert [line.get_label() for line in ari_ax.get_lines()] == ["ria"]  # pets has no ARI
    assert [line.get_label() for line in err_ax.get_lines()] == ["ria", "pets"]
    with pytest.raises(ValueError, match="no learning curve for 'hopper'"):
        plot_curves(tmp_path, "hopper")


def test_empty_folder_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match=r"no runs in .*ENV/METHOD/seedN/metrics\.json"):
        main(["report", str(tmp_path)])
    with pytest.raises(SystemExit, match="no runs in .*missing"):
        main(["report", str(tmp_path / "missing")])


@pytest.mark.skipif(not STUDY_RESULTS.exists(), reason="no stored study results")
def test_format_report_on_the_study_results():
    from ria_core.experiment.results import load_results

    text = format_report(STUDY_RESULTS)
    for env in set(load_results(STUDY_RESULTS)["env"]):  # every stored family has its section
        assert f"=== {env}" in text
    assert "Paired comparisons" in text and "ria_symmetric" in text
    # Each family of the balanced re-run prints the paper's five metrics beside its own.
    families = sorted(set(load_results(STUDY_RESULTS)["env"]))
    sections = text.split("=== ")[1:]
    for env in families:
        (section,) = [s for s in sections if s.startswith(f"{env}:")]
        assert "The paper's five clustering metrics" in section, env
        for title in ("homogeneity", "completeness", "v-measure", "ARI", "AMI"):
            assert title in section, (env, title)


def test_load_losses_reads_complete_runs_only_and_tags_them(tmp_path):
    _write_run(tmp_path, "ria", 0, ari=_splits(0.5, 0.4))
    _write_run(tmp_path, "ria", 1, ari=_splits(0.5, 0.4))
    done = tmp_path / "pendulum" / "ria" / "seed0" / "losses.csv"
    done.write_text(
        "iteration,epoch,steps,total,dist,acde_all\n0,0,10,1.5,0.01,0.1\n0,1,10,1.2,0.02,0.4\n"
    )
    running = tmp_path / "pendulum" / "ria" / "seed1" / "losses.csv"
    (running.parent / "metrics.json").unlink()  # a run still training: no metrics.json yet
    running.write_text("")
    from ria_core.experiment.results import load_losses

    log = load_losses(tmp_path)
    assert len(log) == 2 and set(log["seed"]) == {0}
    assert log["method"].unique().tolist() == ["ria"] and log["env"].unique().tolist() == [
        "pendulum"
    ]
    assert (log["dist"] / log["acde_all"]).round(3).tolist() == [0.1, 0.05]


def test_load_results_reads_the_pair_aurocs(tmp_path):
    _write_run(tmp_path, "ria", 0, ari=_splits(0.5, 0.4))
    _write_run(tmp_path, "pets", 0)
    df = load_results(tmp_path).set_index("method")
    assert df.loc["ria", "w_auroc"] == 0.5
    assert math.isnan(df.loc["ria", "head_auroc"])  # null in analysis.json: no head
    assert math.isnan(df.loc["pets", "w_auroc"])  # no analysis.json at all
