"""The run-folder readers: what they return from a stored run, and one line for a damaged file."""

import json
import math
from pathlib import Path

import pytest

from ria_core.experiment.run_folder import (
    CONFIG,
    ITERATIONS,
    METRICS,
    metrics_row,
    read_config,
    read_iterations,
    read_metrics,
    run_dir_for,
)
from ria_core.files import DamagedRunError, remove_temporaries

STORED = Path(__file__).resolve().parents[1] / "results" / "returns"


def test_the_readers_agree_with_the_stored_files():
    run = run_dir_for(STORED, "pendulum", "ria", 0)
    metrics = json.loads((run / METRICS).read_text())
    assert read_metrics(run) == metrics
    assert read_iterations(run) == json.loads((run / ITERATIONS).read_text())
    assert read_config(run) == read_config(run / CONFIG)  # a folder or its config.json
    assert read_config(run).seed == 0 and read_config(run).scale == "returns"
    row = metrics_row(run)
    assert (row["env"], row["method"], row["seed"]) == ("pendulum", "ria", 0)
    assert row["test_return"] == metrics["test_return"]["mean"]
    assert row["commit"] == metrics["provenance"]["commit"]
    assert not math.isnan(row["knn_accuracy_train"])  # from analysis.json


def test_a_damaged_metrics_or_iterations_file_is_named_in_one_line(tmp_path):
    (tmp_path / METRICS).write_text('{"env": "pendulum"}')
    with pytest.raises(DamagedRunError, match=r"metrics.json.*no method, seed, scale"):
        read_metrics(tmp_path)
    (tmp_path / ITERATIONS).write_text('{"not": "a list"}')
    with pytest.raises(DamagedRunError, match="not an iterations.json"):
        read_iterations(tmp_path)


def test_remove_temporaries_takes_only_the_temporaries_of_killed_writes(tmp_path):
    keep = [tmp_path / "metrics.json", tmp_path / "notes.tmp.txt"]
    stray = [tmp_path / ".metrics.json.1a2b3c4d.tmp", tmp_path / ".model.pt.00ff00ff.tmp"]
    for path in keep + stray:
        path.write_text("x")
    assert remove_temporaries(tmp_path) == sorted(stray)
    assert sorted(tmp_path.iterdir()) == sorted(keep)
