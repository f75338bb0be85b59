"""Reading paired comparisons in words: the sentence and table makers of the research record.

The record notebooks (``notebooks/r*_*.py``) display tables of :func:`paired_comparisons` and
:func:`measured_comparisons` (:mod:`ria_core.experiment.report`), and say in words what each
verdict reads. The words are generated here from the tables, so text and numbers cannot drift:

* views: :func:`narrow` (raw intervals) and :func:`corrected_view` (Holm intervals), the
  display forms of a comparisons table; :func:`comparison_row`, :func:`cells` and
  :func:`verdicts_of` pick rows of one;
* sentences: :func:`answer_sentences` (one line per corrected verdict, for the pairs the
  paper ranks), :func:`verdict_sentences` (the same, raw, per pair), :func:`ablation_sentences`
  (pairs the paper does not rank), :func:`robustness_sentence` (which verdicts hold under every
  reading of :func:`ria_core.experiment.robustness.load_robustness`), :func:`raw_reading`;
* small helpers: :func:`say` (print wrapped to the book's text column), :func:`name_list`.
"""

from __future__ import annotations

import textwrap

import pandas as pd

from ria_core.experiment.report import MEASURED_NAMES

VERDICT_WORDS: dict[str, str] = {
    "agrees": "**The paper's ranking holds**, the corrected interval excluding 0 on RIA's side",
    "contradicts": "**The paper's ranking is reversed**, the corrected interval excluding 0 "
    "on the other side",
    "undecided": "**Not shown**, the corrected interval containing 0",
}
"""How :func:`answer_sentences` opens the line of each corrected verdict."""

READINGS: dict[str, str] = {
    "final": "the final step alone",
    "neighbour": "one curve point earlier",
    "refit": "the final step with K-means refitted",
    "rerun": "the two-thread repeat, with other float rounding",
}
"""The columns of a robustness table beside ``estimate`` (the estimator fixed before the runs),
and how sentences name them."""


def say(text: str, indent: str = "") -> None:
    """Print ``text`` wrapped to 80 characters (what the book's text column holds), its
    continuation lines indented under the first."""
    print(textwrap.fill(text, width=80, initial_indent=indent, subsequent_indent=indent + "    "))


def name_list(items) -> str:
    """ "`a`", "`a` and `b`", "`a`, `b` and `c`" (each item in backquotes)."""
    names = [f"`{b}`" for b in items]
    if not names:
        return ""
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def narrow(table: pd.DataFrame) -> pd.DataFrame:
    """A comparisons table as a narrow one to display: indexed by pair and metric (each pair
    named once), the interval in one column, three significant digits. Its verdicts are read
    from the raw 95% interval, and the column says so."""
    return (
        table.assign(
            pair=table["method"] + " − " + table["baseline"],
            seeds=table["n_seeds"],
            mean=table["mean_diff"].map("{:+.3g}".format),
            interval=[
                f"[{lo:+.3g}, {hi:+.3g}]"
                for lo, hi in zip(table["ci_low"], table["ci_high"], strict=True)
            ],
        )
        .set_index(["pair", "metric"])[["seeds", "mean", "interval", "verdict"]]
        .rename(columns={"interval": "95% interval", "verdict": "verdict (raw interval)"})
    )


def corrected_view(table: pd.DataFrame, names: dict[str, str]) -> pd.DataFrame:
    """A comparisons table to read: per pair and measure (named by ``names``) the seeds, the mean
    difference, the Holm-corrected interval and the verdict read from it."""
    return (
        table.assign(
            pair=table["method"] + " − " + table["baseline"],
            measure=table["metric"].map(names),
            mean=table["mean_diff"].map("{:+.3g}".format),
            holm=[
                f"[{lo:+.3g}, {hi:+.3g}]"
                for lo, hi in zip(
                    table["ci_low_corrected"], table["ci_high_corrected"], strict=True
                )
            ],
        )
        .set_index(["pair", "measure"])[["n_seeds", "mean", "holm", "verdict"]]
        .rename(columns={"n_seeds": "seeds", "holm": "Holm interval"})
    )


def comparison_row(method: str, baseline: str, metric: str, table: pd.DataFrame) -> pd.Series:
    """The one row of ``table`` for a pair and metric (an error if there is not exactly one)."""
    rows = table[
        (table["method"] == method) & (table["baseline"] == baseline) & (table["metric"] == metric)
    ]
    if len(rows) != 1:
        raise KeyError(f"{len(rows)} rows for {method} - {baseline} on {metric}")
    return rows.iloc[0]


def cells(table: pd.DataFrame, column: str, value) -> set[tuple[str, str]]:
    """The (baseline, metric) of the rows of ``table`` whose ``column`` is ``value``."""
    rows = table[table[column] == value]
    return set(zip(rows["baseline"], rows["metric"], strict=True))


def verdicts_of(table: pd.DataFrame, method: str, baseline: str) -> pd.Series:
    """The verdicts of one pair of ``table``, indexed by metric."""
    rows = table[(table["method"] == method) & (table["baseline"] == baseline)]
    return rows.set_index("metric")["verdict"]


def corrected_width(row: pd.Series) -> float:
    """The width of a comparison's Holm-corrected interval."""
    return float(row["ci_high_corrected"] - row["ci_low_corrected"])


def mean_of(frame: pd.DataFrame, method: str, column: str, env: str = "pendulum") -> float:
    """Mean over the seeds of ``method`` on ``env`` of one column of a results frame."""
    sub = frame[(frame["env"] == env) & (frame["method"] == method)]
    return float(sub[column].mean())


def pair_list(rows: pd.DataFrame, table: pd.DataFrame, metric_names: dict[str, str]) -> str:
    """The comparisons of ``rows`` by pair: "`ria` vs `cadm` on *pooled ARI*, ..."; a pair
    with every one of its measures of ``table`` in ``rows`` reads "on all N measures"."""
    parts = []
    for (method, baseline), sub in rows.groupby(["method", "baseline"], sort=False):
        total = int(((table["method"] == method) & (table["baseline"] == baseline)).sum())
        names = [f"*{metric_names[m]}*" for m in sub["metric"]]  # names may hold commas
        what = f"all {total} measures" if len(sub) == total > 1 else ", ".join(names)
        parts.append(f"`{method}` vs `{baseline}` on {what}")
    return "; ".join(parts)


def answer_sentences(table: pd.DataFrame, metric_names: dict[str, str]) -> str:
    """Markdown: one line per corrected verdict of ``table`` (the pairs the paper ranks), then
    one on where the raw intervals read differently (``metric_names``: the measures' names)."""
    n = len(table)
    lines = []
    for verdict in ("agrees", "contradicts", "undecided"):
        rows = table[table["verdict"] == verdict]
        where = (
            f"in {len(rows)} of the {n} comparisons: {pair_list(rows, table, metric_names)}"
            if len(rows)
            else f"in none of the {n} comparisons"
        )
        lines.append(f"- {VERDICT_WORDS[verdict]}, {where}.")
    changed = table[table["verdict"] != table["verdict_raw"]]
    if changed.empty:
        lines.append("- Read from the raw 95% intervals, every verdict is the same.")
    else:
        after = " or ".join(f"*{v}*" for v in changed["verdict"].unique())
        lines.append(
            f"- Read from the raw 95% intervals, {len(changed)} of the {n} verdicts "
            + ("differs, " if len(changed) == 1 else "differ, ")
            + ("" if len(changed) == 1 else "each ")
            + f"{after} after the correction; read raw:\n"
            + "\n".join(
                f"  - *{raw}* for {pair_list(sub, table, metric_names)}."
                for raw, sub in changed.groupby("verdict_raw", sort=False)
            )
        )
    return "\n".join(lines)


def verdict_sentences(table: pd.DataFrame, metric_names: dict[str, str]) -> str:
    """Markdown: one line per pair the paper ranks, which metrics agree, contradict, or
    neither (the verdicts of ``table``'s ``verdict`` column, raw or corrected as it holds)."""
    lines = []
    for (method, baseline), rows in table[table["paper_ranks"]].groupby(
        ["method", "baseline"], sort=False
    ):
        parts = []
        for verdict in ("agrees", "contradicts", "undecided"):
            names = [metric_names[m] for m in rows.loc[rows["verdict"] == verdict, "metric"]]
            if names:
                parts.append(f"*{verdict}* on {', '.join(names)}")
        n = int(rows["n_seeds"].max())
        seeds = f"{n} seed" + ("s" if n != 1 else "")
        lines.append(f"- `{method}` vs `{baseline}` ({seeds}): " + "; ".join(parts) + ".")
    return "\n".join(lines)


def ablation_sentences(table: pd.DataFrame, names: dict[str, str]) -> str:
    """Markdown: one line per pair the paper does not rank, on which measures which side is
    better, and where nothing is shown."""
    lines = []
    for (method, baseline), rows in table.groupby(["method", "baseline"], sort=False):
        parts = []
        for verdict, who in (
            ("first better", f"`{method}` better"),
            ("second better", f"`{baseline}` better"),
            ("undecided", "not shown"),
        ):
            picked = [f"*{names[m]}*" for m in rows.loc[rows["verdict"] == verdict, "metric"]]
            if picked:
                parts.append(f"{who} on {', '.join(picked)}")
        n = int(rows["n_seeds"].max())
        lines.append(f"- `{method}` vs `{baseline}` ({n} seeds): " + "; ".join(parts) + ".")
    return "\n".join(lines)


def where_it_changes(row: pd.Series) -> str:
    """The readings (:data:`READINGS`) under which a robustness ``row``'s verdict is not the
    estimator's, grouped by the verdict they give. The refit reading counts only for the ARIs:
    the other measures involve no K-means, so under it they are the final step's."""
    shown = [c for c in READINGS if c in row and (c != "refit" or row["metric"].startswith("ari"))]
    changed = [c for c in shown if row[c] != row["estimate"]]
    return "; ".join(
        f"{verdict} under " + " and ".join(READINGS[c] for c in changed if row[c] == verdict)
        for verdict in dict.fromkeys(row[c] for c in changed)
    )


def _named(row: pd.Series, names: dict[str, str]) -> str:
    return f"`{row['method']}` vs `{row['baseline']}` on *{names[row['metric']]}*"


def robustness_sentence(
    table: pd.DataFrame, names: dict[str, str] = MEASURED_NAMES, section: str = ""
) -> str:
    """Markdown: which decided verdicts of a robustness ``table`` hold under every reading, and
    under which readings each of the others changes; then the undecided ones another reading
    would decide. ``section``: where the readings are explained (a link), said once."""
    decided = table[table["estimate"] != "undecided"]
    unsure = table[(table["estimate"] == "undecided") & table["fragile"]]
    tail = (
        f" Of the undecided, {len(unsure)} would be decided under another reading: "
        + "; ".join(f"{_named(r, names)} ({where_it_changes(r)})" for _, r in unsure.iterrows())
        + "."
        if len(unsure)
        else ""
    )
    if decided.empty:
        return (
            "Read as fixed before the runs (the mean of each run's last three curve points), "
            "no verdict is decided"
            + (
                "." + tail
                if len(unsure)
                else ", and none would be under any of the other readings."
            )
        )
    holding, fragile = decided[~decided["fragile"]], decided[decided["fragile"]]
    text = f"Of the {len(decided)} decided verdicts, **{len(holding)} hold under every other "
    text += "reading**" + (f" ({section})" if section else "")
    text += (": " if len(holding) else "") + "; ".join(
        _named(r, names) for _, r in holding.iterrows()
    )
    if fragile.empty:
        return text + "." + tail
    return (
        text
        + f". The other {len(fragile)} are **fragile**, each changing under some reading: "
        + "; ".join(f"{_named(r, names)} ({where_it_changes(r)})" for _, r in fragile.iterrows())
        + "."
        + tail
    )


def fragile_list(table: pd.DataFrame, readings: list[str], names: dict[str, str]) -> str:
    """Markdown: how many verdicts of a robustness ``table`` change under another reading, and
    each such verdict under every one of ``readings``."""
    fragile = table[table["fragile"]]
    text = f"{len(fragile)} of the {len(table)} verdicts change under another reading"
    if fragile.empty:
        return text + "."
    return (
        text
        + ": "
        + "; ".join(
            f"`{r['method']}` vs `{r['baseline']}` on {names[r['metric']]} ("
            + ", ".join(f"{c}: *{r[c]}*" for c in readings)
            + ")"
            for _, r in fragile.iterrows()
        )
        + "."
    )


def raw_reading(row: pd.Series) -> str:
    """A comparison row as "+0.012 [-0.030, +0.054] (5 seeds, raw), undecided"."""
    return (
        f"{row['mean_diff']:+.3g} [{row['ci_low']:+.3g}, {row['ci_high']:+.3g}] "
        f"({int(row['n_seeds'])} seeds, raw), {row['verdict']}"
    )
