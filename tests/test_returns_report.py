"""`ria report` on runs with zero-shot returns: the paper's Table 1 layout, returns per test
setting, Holm-corrected paired comparisons and the return-against-iteration figure, from
hand-written results."""

import json
from pathlib import Path

import numpy as np
import pytest

from ria_core.experiment.cli import main
from ria_core.experiment.report import (
    RETURN_PAIRS,
    format_report,
    iterations_to_plateau,
    plot_return_curves,
    return_comparisons,
    returns_table,
    setting_returns_table,
)
from ria_core.experiment.results import load_results, load_return_curves

# Per seed: ria's mean return, and each baseline's difference from it (ria - baseline).
RIA = {0: -600.0, 1: -620.0, 2: -580.0}
GAPS = {"no_intervention": (10.0, 20.0, 30.0), "pets": (300.0, 310.0, 290.0)}


def _write(folder: Path, method: str, seed: int, mean: float) -> None:
    d = folder / "pendulum" / method / f"seed{seed}"
    d.mkdir(parents=True)
    # Two test settings (0 and 5), one episode each, symmetric about the mean.
    per_setting = {"0": mean - 50.0, "5": mean + 50.0}
    metrics = {
        "env": "pendulum",
        "method": method,
        "seed": seed,
        "scale": "smoke",
        "test_return": {"mean": mean, "std": 50.0, "per_setting": per_setting},
        "prediction_error": {"test": 0.1, "train": 0.01},
        "config": {"collect": "mpc"},
        "return_curve": [
            {"iteration": 0, "transitions": 100, "test_return": mean - 200, "test_return_std": 1},
            {"iteration": 1, "transitions": 200, "test_return": mean, "test_return_std": 1},
        ],
    }
    (d / "metrics.json").write_text(json.dumps(metrics))


@pytest.fixture()
def folder(tmp_path):
    for seed, mean in RIA.items():
        _write(tmp_path, "ria", seed, mean)
        for method, gaps in GAPS.items():
            _write(tmp_path, method, seed, mean - gaps[seed])
    return tmp_path


def test_table_one_has_our_mean_and_std_beside_the_papers(folder):
    table = returns_table(load_results(folder), "pendulum")
    assert list(table.index) == ["ria", "no_intervention", "pets"]
    assert table.loc["ria", "mean"] == pytest.approx(-600.0)
    assert table.loc["ria", "std"] == pytest.approx(np.std(list(RIA.values())), abs=0.05)
    assert table.loc["ria", "paper"] == -587.5 and table.loc["pets", "paper"] == -1103
    assert np.isnan(table.loc["no_intervention", "paper"])  # only in the paper's figures
    assert (table["seeds"] == 3).all()


def test_table_one_shows_no_std_for_a_method_with_one_seed(tmp_path):
    _write(tmp_path, "ria", 0, -600.0)
    _write(tmp_path, "ria", 1, -640.0)
    _write(tmp_path, "pets", 0, -900.0)
    table = returns_table(load_results(tmp_path), "pendulum")
    assert table.loc["ria", "std"] == pytest.approx(20.0)  # ddof=0 over two seeds
    assert np.isnan(table.loc["pets", "std"]) and table.loc["pets", "seeds"] == 1


def test_returns_per_setting_are_means_over_seeds(folder):
    table = setting_returns_table(folder, "pendulum")
    assert len(table) == 2  # the two settings evaluated
    assert table["ria"].iloc[0] == pytest.approx(-650.0) and table["ria"].iloc[1] == -550.0


def test_paired_comparisons_read_the_paper_ranked_pairs_with_holm(folder):
    table = return_comparisons(load_results(folder), "pendulum").set_index("baseline")
    assert set(table.index) == {"no_intervention", "pets"}  # pairs with both methods here
    assert table.loc["no_intervention", "mean_diff"] == pytest.approx(20.0)
    assert table.loc["pets", "mean_diff"] == pytest.approx(300.0)
    # pets: a large, steady gap survives the correction; no_intervention's (10, 20, 30 at 3
    # seeds: t interval 20 ± 24.8) does not even survive uncorrected.
    assert table.loc["pets", "verdict"] == "agrees"
    assert table.loc["no_intervention", "verdict_raw"] == "undecided"
    assert (table["ci_low_corrected"] <= table["ci_low"]).all()
    assert all(p.paper_ranks for p in RETURN_PAIRS if p.baseline != "true_label")


def test_the_figure_has_one_line_per_method_over_iterations(folder):
    curves = load_return_curves(folder)
    assert len(curves) == 2 * 3 * 3 and set(curves["iteration"]) == {0, 1}
    fig = plot_return_curves(folder, "pendulum")
    lines = fig.axes[0].get_lines()
    assert [line.get_label() for line in lines] == ["ria", "no_intervention", "pets"]
    assert list(lines[0].get_ydata()) == pytest.approx([-800.0, -600.0])


def test_report_prints_the_returns_and_writes_the_figure(folder, capsys):
    text = format_report(folder)
    assert "zero-shot returns" in text and "-587.5" in text
    assert main(["report", str(folder)]) == 0
    assert (folder / "pendulum" / "returns.png").stat().st_size > 0
    assert "returns.png" in capsys.readouterr().out


def test_a_folder_without_return_curves_says_so(tmp_path):
    _write(tmp_path, "ria", 0, -600.0)
    metrics = tmp_path / "pendulum/ria/seed0/metrics.json"
    m = json.loads(metrics.read_text())
    del m["return_curve"]
    metrics.write_text(json.dumps(m))
    with pytest.raises(ValueError, match="return_curve=True"):
        plot_return_curves(tmp_path, "pendulum")


@pytest.mark.parametrize(
    ("returns", "expected"),
    [
        # best last (-500): -520 is within 10% of it, -600 is not -> 3 iterations, still rising
        ([-1000, -600, -520, -500], (3, True)),
        # best at iteration 1, then the curve falls out of the band again: no count
        ([-1000, -500, -520, -700], (None, False)),
        # inside the band from the start
        ([-105, -100, -102], (1, False)),
        # positive returns: the band is below the best by 10% of it
        ([10.0, 95.0, 100.0, 91.0], (2, False)),
    ],
)
def test_iterations_to_plateau_reads_the_rule_by_hand(returns, expected):
    assert iterations_to_plateau(returns) == expected


@pytest.mark.parametrize(
    ("returns", "tolerance"), [([], 0.1), ([1.0, float("nan")], 0.1), ([1.0], 1.5)]
)
def test_iterations_to_plateau_rejects_bad_input(returns, tolerance):
    with pytest.raises(ValueError, match="returns must be|tolerance must be"):
        iterations_to_plateau(returns, tolerance)


def test_group_returns_average_each_test_groups_settings_and_compare_per_group(folder):
    from ria_core.experiment.report import (
        group_return_comparisons,
        group_returns,
        return_group_names,
    )

    # Settings 0 and 5 lie in pendulum's test groups 0 and 1 (four settings each).
    names = return_group_names("pendulum")
    assert names["group_0"] == "mass 0.2-0.4, length 1.6-1.8" and len(names) == 4
    wide = group_returns(folder, "pendulum").set_index(["method", "seed"])
    assert list(wide.filter(like="group_").columns) == ["group_0", "group_1"]
    assert wide.loc[("ria", 0), "group_0"] == pytest.approx(-650.0)
    assert wide.loc[("ria", 0), "group_1"] == pytest.approx(-550.0)
    table = group_return_comparisons(folder, "pendulum")
    pets = table[table["baseline"] == "pets"].set_index("metric")
    # Both settings of a run move with its mean, so each group's gap is the run's gap.
    assert pets.loc["group_0", "differences"] == pytest.approx(GAPS["pets"])
    assert (table["verdict"] == table["verdict_raw"]).all()  # raw intervals: no correction
    assert "per test group" in format_report(folder)


def test_group_errors_average_the_test_settings_errors_of_each_group(tmp_path):
    from ria_core.experiment.report import group_errors

    d = tmp_path / "pendulum" / "ria" / "seed0"
    d.mkdir(parents=True)
    # Test settings 0 and 1 (group 0) and 4 (group 1); a training setting that must not count.
    test = {"0": 1.0, "1": 3.0, "4": 10.0}
    detail = {
        "test": {"raw": {"per_setting": test}, "normalised": {"per_setting": test}},
        "train": {"raw": {"per_setting": {"0": 99.0}}, "normalised": {"per_setting": {"0": 99.0}}},
    }
    metrics = {"env": "pendulum", "method": "ria", "seed": 0, "scale": "smoke"}
    metrics |= {"test_return": None, "prediction_error": {"test": 1.0, "train": 99.0}}
    (d / "metrics.json").write_text(json.dumps({**metrics, "prediction_error_detail": detail}))
    row = group_errors(tmp_path, "pendulum").iloc[0]
    assert row["group_0"] == pytest.approx(2.0) and row["group_1"] == pytest.approx(10.0)
    with pytest.raises(ValueError, match="allowed: normalised, raw"):
        group_errors(tmp_path, "pendulum", space="log")
