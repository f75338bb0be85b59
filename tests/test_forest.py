"""The forest plot of paired comparisons draws what the table holds, row by row."""

import matplotlib.colors as mcolors
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection, PathCollection

from ria_core.analysis.forest import FOREST_COLUMNS, VERDICT_COLOURS, plot_forest
from ria_core.experiment.report import paired_comparisons


def _table() -> pd.DataFrame:
    # Two metrics, three pairs in the first and two in the second; every verdict once at least,
    # and one row whose correction changes its verdict.
    rows = [
        ("ria", "no_intervention", "ari_train", True, 10, 0.02, -0.02, 0.06, -0.05, 0.09),
        ("ria", "cadm", "ari_train", True, 10, 0.23, 0.15, 0.32, 0.09, 0.38),
        ("ria", "tmcl", "ari_train", True, 10, 0.16, 0.06, 0.26, -0.01, 0.34),
        ("ria", "cadm", "pred_error_test", False, 5, 3e-4, 1e-4, 5e-4, 0.5e-4, 6e-4),
        ("ria", "tmcl", "pred_error_test", False, 5, -9e-4, -1.6e-3, -2e-4, -2e-3, -1e-4),
    ]
    table = pd.DataFrame(rows, columns=FOREST_COLUMNS[:-1])
    table["verdict"] = ["undecided", "agrees", "undecided", "contradicts", "agrees"]
    table["verdict_raw"] = ["undecided", "agrees", "agrees", "contradicts", "agrees"]
    return table


def _drawn(ax, gid):
    found = [c for c in ax.collections if c.get_gid() == gid]
    assert len(found) == 1, (gid, found)
    return found[0]


def _same_colours(drawn, verdicts):
    expected = np.array([mcolors.to_rgba(VERDICT_COLOURS[v]) for v in verdicts])
    got = drawn.get_edgecolor() if isinstance(drawn, LineCollection) else drawn.get_facecolor()
    np.testing.assert_allclose(got[:, :3], expected[:, :3])


def test_one_panel_per_metric_and_one_row_per_comparison():
    table = _table()
    fig = plot_forest(table, metric_names={"ari_train": "ARI on the training settings"})
    axes = [ax for ax in fig.axes if ax.get_gid()]
    assert [ax.get_gid() for ax in axes] == ["ari_train", "pred_error_test"]
    labels = [t.get_text() for ax in axes for t in ax.get_yticklabels()]
    assert len(labels) == len(table)
    assert labels[0] == "ria − no_intervention (10)" and labels[-1] == "ria − tmcl (5)"
    assert axes[0].get_title(loc="left").startswith("ARI on the training settings (higher")
    assert axes[1].get_title(loc="left").startswith("pred_error_test (lower")  # no name given


def test_the_intervals_and_means_drawn_are_the_tables():
    table = _table()
    fig = plot_forest(table)
    for ax in (ax for ax in fig.axes if ax.get_gid()):
        rows = table[table["metric"] == ax.get_gid()]
        y = np.arange(len(rows))
        for gid, low, high in (
            ("raw", "ci_low", "ci_high"),
            ("corrected", "ci_low_corrected", "ci_high_corrected"),
        ):
            segments = np.array(_drawn(ax, gid).get_segments())  # [rows, 2 ends, (x, y)]
            np.testing.assert_allclose(segments[:, 0, 0], rows[low])
            np.testing.assert_allclose(segments[:, 1, 0], rows[high])
            np.testing.assert_allclose(segments[:, 0, 1], y)
        means = _drawn(ax, "mean")
        assert isinstance(means, PathCollection)
        np.testing.assert_allclose(means.get_offsets(), np.column_stack([rows["mean_diff"], y]))


def test_colours_follow_the_verdicts_corrected_for_the_line_raw_for_the_bar():
    table = _table()
    fig = plot_forest(table)
    for ax in (ax for ax in fig.axes if ax.get_gid()):
        rows = table[table["metric"] == ax.get_gid()]
        _same_colours(_drawn(ax, "corrected"), rows["verdict"])
        _same_colours(_drawn(ax, "mean"), rows["verdict"])
        _same_colours(_drawn(ax, "raw"), rows["verdict_raw"])
        notes = [t.get_text() for t in ax.texts]
        expected = [
            v if v == raw else f"{v} (raw: {raw})"
            for v, raw in zip(rows["verdict"], rows["verdict_raw"], strict=True)
        ]
        assert notes == expected
    assert VERDICT_COLOURS["agrees"] == VERDICT_COLOURS["first better"]
    assert VERDICT_COLOURS["contradicts"] == VERDICT_COLOURS["second better"]
    assert len({VERDICT_COLOURS[v] for v in ("agrees", "contradicts", "undecided")}) == 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["raw interval", "corrected interval", "agrees", "contradicts", "undecided"]


def test_without_verdict_raw_the_bar_takes_the_verdict():
    table = _table().drop(columns="verdict_raw")
    ax = next(ax for ax in plot_forest(table).axes if ax.get_gid() == "ari_train")
    _same_colours(_drawn(ax, "raw"), table["verdict"][:3])
    assert [t.get_text() for t in ax.texts] == ["undecided", "agrees", "undecided"]


def test_a_table_of_paired_comparisons_draws_as_it_is():
    # The real producer: paired_comparisons' columns are what plot_forest reads.
    runs = [
        {"env": "pendulum", "method": m, "seed": s, "cluster_train_ari": a + b * s}
        for m, a, b in (("ria", 0.5, 0.1), ("no_intervention", 0.3, 0.07))
        for s in range(4)
    ]
    table = paired_comparisons(pd.DataFrame(runs), "pendulum")
    assert set(FOREST_COLUMNS) <= set(table.columns)
    ax = next(ax for ax in plot_forest(table).axes if ax.get_gid() == "ari_train")
    segments = np.array(_drawn(ax, "corrected").get_segments())
    bounds = table[["ci_low_corrected", "ci_high_corrected"]].iloc[0].to_numpy(float)
    assert bounds[0] < bounds[1]
    np.testing.assert_allclose(segments[0, :, 0], bounds)


def test_an_empty_or_incomplete_table_is_refused():
    with pytest.raises(ValueError, match="no comparison"):
        plot_forest(_table().iloc[:0])
    with pytest.raises(ValueError, match="ci_low_corrected"):
        plot_forest(_table().drop(columns="ci_low_corrected"))
