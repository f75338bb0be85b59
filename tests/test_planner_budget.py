"""The planner budget chosen by ``bench/planner_budget.py``: its figure and its name."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from ria_core import Config, plot_planner_budget

BENCH = Path(__file__).resolve().parent.parent / "bench" / "results" / "planner_budget.json"


def _result() -> dict:
    """A made-up result in the JSON's layout: three budgets, the middle one chosen."""

    def budget(h, p, i, train, test, seconds):
        return {
            "name": f"H{h} P{p} I{i}",
            "horizon": h,
            "population": p,
            "iterations": i,
            "evaluations_per_env_step": h * p * i * 5,
            "model_cpu_s_per_env_step": seconds,
            "oracle_cpu_s_per_env_step": seconds / 50,
            "returns": {"train": {"mean": train}, "test": {"mean": test}},
        }

    budgets = [
        budget(30, 200, 5, -200.0, -280.0, 1.1),
        budget(20, 100, 3, -203.0, -283.0, 0.2),
        budget(10, 50, 2, -260.0, -330.0, 0.04),
    ]
    return {
        "budgets": budgets,
        "paper_budget": "H30 P200 I5",
        "chosen": {"name": "H20 P100 I3"},
        "tolerance": 0.03,
    }


def test_plot_planner_budget_marks_paper_and_chosen_budgets():
    result = _result()
    fig = plot_planner_budget(result, floor=-0.2)
    train_ax, test_ax = fig.axes[:2]
    # Below the floor of -20%: the cheapest budget on the training settings (-30%), none on
    # the test settings (-17.9%).
    for ax, under in ((train_ax, [0.04]), (test_ax, [])):
        # The budgets' points, the paper's star, the chosen ring.
        assert len(ax.collections) == 3
        assert ax.get_xscale() == "log"
        assert [t.get_text() for t in ax.texts] == ["30/200/5", "20/100/3", "10/50/2"]
        # The triangles below the floor, then the zero and tolerance lines.
        below, zero, tol = ax.lines
        assert list(below.get_xdata()) == under
        assert zero.get_ydata()[0] == 0.0 and tol.get_ydata()[0] == pytest.approx(-0.03)
    # Changes against the paper planner: 0, -1.5%, and -30% drawn on the floor of -20%.
    train = train_ax.collections[0].get_offsets()
    assert list(train[:, 1]) == pytest.approx([0.0, -0.015, -0.2])
    assert list(train_ax.collections[1].get_offsets()[0]) == [1.1, 0.0]  # paper star
    ring = test_ax.collections[2].get_offsets()[0]
    assert list(ring) == pytest.approx([0.2, -3.0 / 280.0])  # chosen ring, test panel
    assert [ax.get_title() for ax in (train_ax, test_ax)] == ["train settings", "test settings"]
    plt.close(fig)


def test_plot_planner_budget_labels_avoid_each_other():
    """Two budgets at one point get their labels at different offsets."""
    result = _result()
    twin = {**result["budgets"][1], "name": "H20 P100 I4", "iterations": 4}
    fig = plot_planner_budget({**result, "budgets": [*result["budgets"], twin]})
    texts = fig.axes[0].texts
    assert texts[1].xyann != texts[3].xyann
    plt.close(fig)


def test_plot_planner_budget_other_costs_and_bad_input():
    result = _result()
    fig = plot_planner_budget(result, cost="evaluations_per_env_step")
    assert list(fig.axes[0].collections[0].get_offsets()[:, 0]) == [150000, 30000, 5000]
    plt.close(fig)
    with pytest.raises(ValueError, match="cost must be one of"):
        plot_planner_budget(result, cost="seconds")
    with pytest.raises(ValueError, match="floor must be below"):
        plot_planner_budget(result, floor=-0.01)
    with pytest.raises(ValueError, match="no budgets"):
        plot_planner_budget({**result, "budgets": []})
    fig, ax = plt.subplots()
    with pytest.raises(ValueError, match="two axes"):
        plot_planner_budget(result, axes=[ax])
    plt.close(fig)


def _knobs(planner) -> tuple[int, int, int, int, int]:
    cem = planner.cem
    return (planner.horizon, cem.population, cem.elites, cem.iterations, planner.particles)


def _row_knobs(row: dict) -> tuple[int, int, int, int, int]:
    keys = ("horizon", "population", "elites", "iterations", "particles")
    return tuple(row[k] for k in keys)


def test_the_stored_choice_follows_the_rule_and_names_library_planners():
    """``bench/results/planner_budget.json``: its choice is what the rule gives on its own
    measurements (recomputed here), and the library's planners are the budgets it names: the
    paper preset's is the rule's choice (within 3% on both splits), the ``returns`` preset's
    the cheapest within 3% on the training settings alone."""
    result = json.loads(BENCH.read_text())
    rows = {b["name"]: b for b in result["budgets"]}
    tol = result["tolerance"]
    paper = rows[result["paper_budget"]]

    def cheapest(splits):
        ok = []
        for b in rows.values():
            changes = [
                (b["returns"][s]["mean"] - paper["returns"][s]["mean"])
                / abs(paper["returns"][s]["mean"])
                for s in splits
            ]
            if min(changes) >= -tol:
                ok.append(b)
        return min(ok, key=lambda b: (b["evaluations_per_env_step"], b["model_cpu_s_per_env_step"]))

    assert cheapest(("train", "test"))["name"] == result["chosen"]["name"]
    assert cheapest(("train",))["name"] == result["cheapest_within_tolerance"]["train"]
    assert cheapest(("test",))["name"] == result["cheapest_within_tolerance"]["test"]
    assert _row_knobs(result["chosen"]) == _knobs(Config.for_scale("paper").planner)
    train_pick = rows[result["cheapest_within_tolerance"]["train"]]
    assert _row_knobs(train_pick) == _knobs(Config.for_scale("returns").planner)
