"""The planner budget chosen by ``bench/planner_budget.py``: its figure and its name."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from ria_core import plot_planner_budget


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
    fig = plot_planner_budget(result)
    ax = fig.axes[0]
    # Per split: the budgets' points, the paper's star, the chosen ring.
    assert len(ax.collections) == 6
    train_points = ax.collections[0].get_offsets()
    assert train_points.shape == (3, 2)
    assert list(train_points[:, 1]) == [-200.0, -203.0, -260.0]
    assert list(ax.collections[1].get_offsets()[0]) == [1.1, -200.0]  # paper star, train
    assert list(ax.collections[5].get_offsets()[0]) == [0.2, -283.0]  # chosen ring, test
    # The tolerance lines sit 3% below the paper planner's return of each split.
    levels = sorted(line.get_ydata()[0] for line in ax.lines if line.get_linestyle() == "--")
    assert levels == pytest.approx([-280.0 * 1.03, -200.0 * 1.03])
    assert ax.get_xscale() == "log"
    assert [t.get_text() for t in ax.texts] == ["30/200/5", "20/100/3", "10/50/2"]
    plt.close(fig)


def test_plot_planner_budget_other_costs_and_bad_input():
    result = _result()
    fig = plot_planner_budget(result, cost="evaluations_per_env_step")
    assert list(fig.axes[0].collections[0].get_offsets()[:, 0]) == [150000, 30000, 5000]
    plt.close(fig)
    with pytest.raises(ValueError, match="cost must be one of"):
        plot_planner_budget(result, cost="seconds")
    with pytest.raises(ValueError, match="no budgets"):
        plot_planner_budget({**result, "budgets": []})
