"""Reading stored results into tables, including an empty or missing results folder."""

import json

import pytest

from ria_core.experiment.results import load_results, mean_std_table, paired_difference, with_paper
from ria_core.paper import TEST_RETURNS


def _write(folder, method, seed, ret):
    d = folder / "pendulum" / method / f"seed{seed}"
    d.mkdir(parents=True)
    metrics = {
        "env": "pendulum",
        "method": method,
        "seed": seed,
        "scale": "book",
        "test_return": {"mean": ret, "std": 1.0},
        "prediction_error": {"test": 0.1, "train": 0.01},
        "wall_time": {"train": 1.0},
        "code_version": "x",
    }
    (d / "metrics.json").write_text(json.dumps(metrics))


def test_tables_from_runs(tmp_path):
    _write(tmp_path, "ria", 0, -600.0)
    _write(tmp_path, "ria", 1, -700.0)
    _write(tmp_path, "cadm", 0, -800.0)
    df = load_results(tmp_path)
    table = with_paper(mean_std_table(df, "test_return", "pendulum"), TEST_RETURNS["pendulum"])
    assert table.loc["ria", "mean"] == -650.0 and table.loc["ria", "std"] == 50.0
    assert table.loc["ria", "seeds"] == 2
    assert table.loc["ria", "paper"] == pytest.approx(-587.5)
    assert table.loc["cadm", "paper"] == pytest.approx(-713.95)


def test_empty_results_give_empty_tables(tmp_path):
    df = load_results(tmp_path)
    assert df.empty
    assert mean_std_table(df, "test_return", "pendulum").empty


def test_paired_difference_uses_shared_seeds_only(tmp_path):
    _write(tmp_path, "ria", 0, -600.0)
    _write(tmp_path, "ria", 1, -700.0)
    _write(tmp_path, "ria_backward", 1, -650.0)
    _write(tmp_path, "ria_backward", 2, -500.0)
    df = load_results(tmp_path)
    diff = paired_difference(df, "test_return", "pendulum", "ria_backward", "ria")
    assert diff["seed"].tolist() == [1]
    assert diff["difference"].tolist() == [50.0]
    assert paired_difference(df, "test_return", "pendulum", "tmcl", "ria").empty
    assert paired_difference(load_results(tmp_path / "none"), "test_return", "x", "a", "b").empty


def test_measured_table_writes_mean_std_and_a_dash_where_a_method_has_no_value():
    import numpy as np
    import pandas as pd

    from ria_core.experiment.report import MEASURED, MEASURED_NAMES, measured_table

    rows = []
    for method, seed, value in (("ria", 0, 0.5), ("ria", 1, 0.7), ("pets", 0, np.nan)):
        row = {"env": "pendulum", "method": method, "seed": seed}
        row.update({column: value for column, _ in MEASURED.values()})
        rows.append(row)
    table = measured_table(pd.DataFrame(rows), "pendulum")
    knn = MEASURED_NAMES["knn_train"]
    assert table.loc[knn, "ria"] == "0.6 ± 0.1"  # std over seeds with ddof=0, as the report's
    assert table.loc[knn, "pets"] == "—"
