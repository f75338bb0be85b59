"""A forest plot of paired comparisons: each difference, its raw and its corrected interval.

:func:`plot_forest` draws a table of :func:`ria_core.experiment.report.paired_comparisons` (one row
per pair of methods and metric): one panel per metric, in the table's order, each with its own x
axis (an ARI difference and an error difference do not share a scale), and in it one row per pair.
Each row shows the mean of the per-seed differences (a dot), the raw interval (``ci_low`` to
``ci_high``, a thick bar) and the one corrected for multiplicity (``ci_low_corrected`` to
``ci_high_corrected``, a thin line with end caps, wider than the raw one), each coloured by
the verdict it gives (:data:`VERDICT_COLOURS`): the corrected line and the dot by ``verdict``,
the raw bar by ``verdict_raw`` where the table has it. A dotted line marks 0: an interval
that does not cross it calls a difference.

The function takes only the table's columns, so it does not depend on how the table was made;
it returns a bare matplotlib ``Figure`` (no pyplot), which a notebook displays and a script
saves.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

VERDICT_COLOURS: dict[str, str] = {
    "agrees": "#1a9850",  # green: the paper's ranking holds
    "first better": "#1a9850",
    "contradicts": "#d73027",  # red: the other way round
    "second better": "#d73027",
    "undecided": "#8c8c8c",  # grey: the interval contains 0
}
"""The colour of each verdict of :func:`ria_core.experiment.report.verdict`: green where the first
method is better (for a pair the paper ranks: the paper's ranking holds), red where the second is,
grey where the interval contains 0."""

FOREST_COLUMNS = (
    "method",
    "baseline",
    "metric",
    "higher_is_better",
    "n_seeds",
    "mean_diff",
    "ci_low",
    "ci_high",
    "ci_low_corrected",
    "ci_high_corrected",
    "verdict",
)
"""The columns of a comparisons table that :func:`plot_forest` reads."""

ROW_HEIGHT = 0.32
"""Inches of figure height per comparison."""
PANEL_HEIGHT = 0.75
"""Inches of figure height per metric panel besides its rows (title, axis, tick labels)."""


def plot_forest(
    table: pd.DataFrame,
    metric_names: Mapping[str, str] | None = None,
    width: float = 8.0,
    raw_label: str = "raw interval",
    corrected_label: str = "corrected interval",
) -> Figure:
    """A forest plot of ``table`` (:func:`ria_core.experiment.report.paired_comparisons`'s columns
    :data:`FOREST_COLUMNS`): one panel per metric, one row per comparison.

    Each row is labelled ``method - baseline (n seeds)``; it draws the mean difference (a dot)
    and the corrected interval (a thin line with caps) in the colour of the row's ``verdict``
    (:data:`VERDICT_COLOURS`), the raw interval (a thick bar) in the colour of ``verdict_raw``
    (of ``verdict`` when the table has no such column), and the verdict at the right, followed
    by the raw one where they differ. ``raw_label`` and ``corrected_label`` name the two
    intervals in the legend. Each panel is titled with the metric's name from ``metric_names``
    (default: its key) and which direction is better. The artists carry ``gid`` ``"raw"``,
    ``"corrected"`` and ``"mean"`` and each panel the metric as its ``gid``, so a test can read
    back what was drawn.
    ValueError when ``table`` is empty or lacks a column.
    """
    missing = [c for c in FOREST_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"plot_forest needs the columns {', '.join(missing)}")
    if table.empty:
        raise ValueError("plot_forest: no comparison to draw")
    names = dict(metric_names or {})
    metrics = list(dict.fromkeys(table["metric"]))
    counts = [int((table["metric"] == m).sum()) for m in metrics]
    heights = [PANEL_HEIGHT + ROW_HEIGHT * n for n in counts]
    fig = Figure(figsize=(width, sum(heights) + 0.8), layout="constrained")
    axes = fig.subplots(len(metrics), 1, squeeze=False, height_ratios=heights)[:, 0]
    for ax, metric in zip(axes, metrics, strict=True):
        rows = table[table["metric"] == metric]
        y = np.arange(len(rows), dtype=float)
        verdicts = rows["verdict"].tolist()
        raw_verdicts = rows["verdict_raw"].tolist() if "verdict_raw" in rows else verdicts
        colours = [VERDICT_COLOURS.get(v, "#000000") for v in verdicts]
        raw_colours = [VERDICT_COLOURS.get(v, "#000000") for v in raw_verdicts]
        ax.hlines(
            y,
            rows["ci_low_corrected"].to_numpy(float),
            rows["ci_high_corrected"].to_numpy(float),
            colors=colours,
            linewidth=1.2,
            gid="corrected",
        )
        # End caps of the corrected interval: short vertical ticks at both ends.
        for bound in ("ci_low_corrected", "ci_high_corrected"):
            ax.scatter(rows[bound].to_numpy(float), y, marker="|", s=90, c=colours, linewidths=1.2)
        ax.hlines(
            y,
            rows["ci_low"].to_numpy(float),
            rows["ci_high"].to_numpy(float),
            colors=raw_colours,
            linewidth=6,
            alpha=0.45,
            gid="raw",
        )
        ax.scatter(
            rows["mean_diff"].to_numpy(float),
            y,
            c=colours,
            s=28,
            zorder=3,
            edgecolors="white",
            linewidths=0.6,
            gid="mean",
        )
        ax.axvline(0.0, color="black", linestyle=":", linewidth=1)
        ax.set_yticks(y, [f"{r.method} − {r.baseline} ({r.n_seeds})" for r in rows.itertuples()])
        ax.set_ylim(len(rows) - 0.5, -0.5)  # the table's first row on top
        for yi, v, raw in zip(y, verdicts, raw_verdicts, strict=True):
            ax.annotate(
                v if raw == v else f"{v} (raw: {raw})",
                (1.0, yi),
                xycoords=("axes fraction", "data"),
                xytext=(6, 0),
                textcoords="offset points",
                va="center",
                fontsize=9,
                color=VERDICT_COLOURS.get(v, "#000000"),
            )
        better = "higher" if bool(rows["higher_is_better"].iloc[0]) else "lower"
        ax.set_title(f"{names.get(metric, metric)} ({better} is better for the first)", loc="left")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
        ax.grid(axis="x", alpha=0.3)
        ax.set_gid(metric)
    handles = [
        Line2D([], [], color="#555555", linewidth=6, alpha=0.45, label=raw_label),
        Line2D([], [], color="#555555", linewidth=1.2, marker="|", label=corrected_label),
    ]
    shown = [*table["verdict"], *(table["verdict_raw"] if "verdict_raw" in table else [])]
    order = list(VERDICT_COLOURS)
    present = sorted(set(shown), key=lambda v: order.index(v) if v in order else len(order))
    handles += [
        Line2D([], [], color=VERDICT_COLOURS.get(v, "#000000"), marker="o", linestyle="", label=v)
        for v in present
    ]
    fig.supxlabel("mean difference, first method minus second (per panel: its own scale)")
    fig.legend(handles=handles, loc="outside upper center", ncols=3, frameon=False)
    return fig
