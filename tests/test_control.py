"""The known-parameters control and the share of the gap, against hand-computed values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ria_core.experiment.control import (
    CONTROL_LEVEL,
    control_text,
    gap_shares,
    read_control,
    share_of_gap,
)


def _runs(values: dict[str, list[float]], env: str = "pendulum") -> pd.DataFrame:
    rows = [
        {"env": env, "method": m, "seed": seed, "test_return": v}
        for m, vs in values.items()
        for seed, v in enumerate(vs)
    ]
    return pd.DataFrame(rows)


def test_the_control_level_is_bonferroni_over_three():
    assert CONTROL_LEVEL == pytest.approx(1 - 0.05 / 3)


def test_read_control_holds_when_the_interval_is_above_zero():
    df = _runs({"known_params": [-300, -310, -320], "pets": [-310, -330, -350]})
    c = read_control(df, "pendulum")
    assert c.differences == (10.0, 20.0, 30.0)
    half = stats.t.ppf((1 + CONTROL_LEVEL) / 2, 2) * 10 / np.sqrt(3)
    assert (c.ci_low, c.ci_high) == pytest.approx((20 - half, 20 + half))
    assert c.holds == (20 - half > 0)
    assert c.status == ("holds" if c.holds else "not shown")


def test_read_control_fails_when_the_interval_covers_zero():
    df = _runs({"known_params": [-300, -400, -350], "pets": [-320, -380, -350]})
    c = read_control(df, "pendulum")
    assert c.mean_diff == pytest.approx(0.0)
    assert not c.holds and c.status == "not shown"
    assert "cannot show a context effect" in control_text(df, "pendulum")


def test_read_control_without_runs_or_with_one_seed():
    assert read_control(_runs({"pets": [-1.0]}), "pendulum").status == "not run"
    one = read_control(_runs({"known_params": [-1.0], "pets": [-2.0]}), "pendulum")
    assert one.status == "too few seeds" and not one.holds


def test_share_of_gap_is_zero_at_pets_and_one_at_the_control():
    pets, known = np.array([-800.0, -700.0]), np.array([-300.0, -400.0])
    assert share_of_gap(pets, pets, known) == 0.0
    assert share_of_gap(known, pets, known) == 1.0
    # gap = -350 - -750 = 400; method mean -650 closes 100 of it
    assert share_of_gap(np.array([-600.0, -700.0]), pets, known) == pytest.approx(0.25)


def test_gap_shares_bootstrap_is_exact_when_every_seed_has_the_same_share():
    # On every seed the method closes exactly half the gap, so every resample gives 0.5.
    df = _runs(
        {
            "pets": [0.0, 0.0, 0.0],
            "known_params": [10.0, 20.0, 40.0],
            "ria": [5.0, 10.0, 20.0],
        }
    )
    table = gap_shares(df, "pendulum").set_index("method")
    assert list(table.index) == ["ria"]
    assert table.loc["ria", "share"] == pytest.approx(0.5)
    assert table.loc["ria", "ci_low"] == pytest.approx(0.5)
    assert table.loc["ria", "ci_high"] == pytest.approx(0.5)
    assert table.loc["ria", "n_seeds"] == 3


def test_gap_shares_is_deterministic_and_brackets_the_estimate():
    rng = np.random.default_rng(1)
    df = _runs(
        {
            "pets": list(-800 + 50 * rng.standard_normal(5)),
            "known_params": list(-350 + 50 * rng.standard_normal(5)),
            "cadm": list(-600 + 80 * rng.standard_normal(5)),
        }
    )
    a, b = gap_shares(df, "pendulum"), gap_shares(df, "pendulum")
    pd.testing.assert_frame_equal(a, b)
    r = a.iloc[0]
    assert r["ci_low"] <= r["share"] <= r["ci_high"]


def test_control_text_gives_the_shares_where_the_control_holds():
    df = _runs(
        {
            "pets": [-800.0, -810.0, -790.0],
            "known_params": [-300.0, -305.0, -298.0],
            "ria": [-550.0, -560.0, -540.0],
        }
    )
    text = control_text(df, "pendulum")
    assert "control: HOLDS" in text and "ria" in text


def test_pairing_check_passes_on_one_digest_per_seed_and_fails_otherwise():
    from ria_core.experiment.control import pairing_check, pairing_text

    df = _runs({"pets": [-1.0, -2.0], "known_params": [0.0, 0.0]})
    df["collect"] = "shared"
    df["data_digest"] = ["a", "b", "a", "b"]  # pets s0, pets s1, known s0, known s1
    table = pairing_check(df, "pendulum")
    assert table["paired"].all() and list(table["methods"]) == [2, 2]
    assert "PASSED" in pairing_text(df, "pendulum")
    df.loc[3, "data_digest"] = "c"
    assert list(pairing_check(df, "pendulum")["paired"]) == [True, False]
    assert "FAILED on seeds 1" in pairing_text(df, "pendulum")
    df["collect"] = "mpc"
    assert pairing_text(df, "pendulum") == ""


def test_plot_gap_shares_draws_one_row_per_method():
    import matplotlib

    matplotlib.use("Agg")
    from ria_core.experiment.control import plot_gap_shares

    df = _runs(
        {
            "pets": [-800.0, -810.0, -790.0],
            "known_params": [-300.0, -305.0, -298.0],
            "ria": [-550.0, -560.0, -540.0],
            "cadm": [-600.0, -500.0, -700.0],
        }
    )
    fig = plot_gap_shares(gap_shares(df, "pendulum"), "test")
    ax = fig.axes[0]
    # Methods in the methods table's order, RIA on top (tick labels run bottom to top).
    assert [t.get_text() for t in ax.get_yticklabels()] == ["cadm", "ria"]
    assert len(ax.lines) >= 4  # an interval and a dot per method
