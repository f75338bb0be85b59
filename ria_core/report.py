"""Tables, paired comparisons and learning curves of a results folder: ``ria report DIR``.

A results folder (``ria sweep`` output) holds ``ENV/METHOD/seedN/`` runs. For each family
(``ENV``) in it, this module gives

* :func:`study_clustering_table`: the K-means clustering scores of the contexts per method, in the
  paper's layout, for the training settings, the test settings or both pooled;
* :func:`prediction_table`: the one-step prediction errors on the test and training settings;
* :func:`paired_comparisons`: per-seed differences between two methods, a Student-t interval
  of their mean and a verdict, for the pairs the paper ranks and for our own ablations;
* :func:`plot_curves`: ARI and prediction error against gradient steps.

:func:`format_report` puts the tables together as the text that ``ria report`` prints, and
:func:`write_curves` saves one ``curves.png`` per family. The book's notebooks call these
functions instead of recomputing the numbers.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Literal, NamedTuple

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ria_core import paper
from ria_core.files import atomic_write
from ria_core.methods import METHODS
from ria_core.results import (
    bootstrap_ci,
    load_curves,
    load_results,
    paired_difference,
    t_interval,
)

CLUSTER_METRICS: dict[str, str] = {
    "homogeneity": "homogeneity",
    "completeness": "completeness",
    "v_measure": "v-measure",
    "ari": "ARI",
    "ami": "AMI",
}
"""Clustering scores (keys of ``analysis.json``) -> column titles, in the paper's order."""

SPLITS: dict[str, str] = {
    "train": "training settings only",
    "test": "test settings only",
    "both": "training and test settings pooled",
}
"""Which settings' contexts were clustered (keys of ``analysis.json``'s ``clustering``)."""


class Pair(NamedTuple):
    """Two methods compared seed by seed: ``method - baseline``."""

    method: str
    baseline: str
    paper_ranks: bool
    """True where the paper reports ``method`` better than ``baseline``."""


PAIRS: tuple[Pair, ...] = (
    Pair("ria", "no_intervention", True),
    Pair("ria", "cadm", True),
    Pair("ria", "tmcl", True),
    Pair("ria_symmetric", "ria", False),
    Pair("no_intervention_symmetric", "no_intervention", False),
    Pair("true_label_symmetric", "true_label", False),
    Pair("ria_symmetric", "no_intervention_symmetric", False),
    Pair("ria", "ria_no_dist", False),
)
"""The pairs the paper ranks, then ours (symmetric vs concat head, the dist loss)."""

COMPARED: dict[str, tuple[str, bool]] = {
    "ari_train": ("cluster_train_ari", True),
    "ari_test": ("cluster_test_ari", True),
    "ari_both": ("cluster_ari", True),
    "pred_error_test": ("pred_error_test", False),
    "pred_error_train": ("pred_error_train", False),
}
"""Metrics of the paired comparisons -> (column of ``load_results``, higher is better)."""

INTERVALS = ("t", "bootstrap")
"""Allowed ``interval`` values of :func:`paired_comparisons`."""
MIN_SEEDS = 2
"""Fewest shared seeds for a verdict: one seed has no spread to make an interval from."""


def _method_order(methods: list[str] | np.ndarray) -> list[str]:
    # The order of ria_core.methods (RIA first, then its baselines and ablations), so every table
    # and figure lists the methods the same way; unknown names go last.
    known = [m for m in METHODS if m in set(methods)]
    return known + sorted(set(methods) - set(known))


def _family(df: pd.DataFrame, env: str) -> pd.DataFrame:
    return df[df["env"] == env] if not df.empty else df


def _summary(
    df: pd.DataFrame,
    env: str,
    columns: dict[str, str],
    paper_values: dict[str, dict[str, float]],
) -> pd.DataFrame:
    """Rows: methods of ``env`` with a value in any of ``columns`` (name -> column of ``df``).
    Columns: ``seeds``, then ``NAME_mean``, ``NAME_std`` (ddof=0) and ``NAME_paper`` per name."""
    out_columns = ["seeds"] + [f"{n}_{s}" for n in columns for s in ("mean", "std", "paper")]
    sub = _family(df, env)
    rows: dict[str, dict[str, float]] = {}
    for method in _method_order(sub["method"].unique()) if not sub.empty else []:
        runs = sub[sub["method"] == method]
        values = {
            name: runs[col].dropna() if col in runs else pd.Series(dtype=float)
            for name, col in columns.items()
        }
        if all(v.empty for v in values.values()):
            continue  # e.g. pets in a clustering table: it learns no context to cluster
        ours_in_paper = paper_values.get(paper.METHOD_NAMES.get(method, method), {})
        row: dict[str, float] = {"seeds": max(len(v) for v in values.values())}
        for name, v in values.items():
            row[f"{name}_mean"] = v.mean()
            row[f"{name}_std"] = v.std(ddof=0)
            row[f"{name}_paper"] = ours_in_paper.get(name, np.nan)
        rows[method] = row
    table = pd.DataFrame.from_dict(rows, orient="index", columns=out_columns)
    table.index.name = "method"
    return table


def study_clustering_table(df: pd.DataFrame, env: str, split: str = "both") -> pd.DataFrame:
    """Clustering scores of ``env``'s contexts over seeds, beside the paper's.

    ``df`` is :func:`ria_core.results.load_results`'s table; ``split`` is ``"train"``,
    ``"test"`` or ``"both"`` (the two pooled), the settings whose contexts were clustered. The
    paper does not say which it used, so its values stand beside each. (For one run's scores,
    laid out the same way, see :func:`ria_core.analysis.clustering_table`.)

    Rows: the methods with an ``analysis.json`` (not ``pets``), in ``ria_core.methods`` order.
    Columns: ``seeds`` (runs with scores), then for each metric of :data:`CLUSTER_METRICS`
    (``homogeneity``, ``completeness``, ``v_measure``, ``ari``, ``ami``) ``METRIC_mean``,
    ``METRIC_std`` (over seeds, ddof=0) and ``METRIC_paper`` (NaN where the paper has none).
    """
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; allowed: {', '.join(SPLITS)}")
    prefix = "cluster_" if split == "both" else f"cluster_{split}_"
    columns = {metric: prefix + metric for metric in CLUSTER_METRICS}
    return _summary(df, env, columns, paper.CLUSTERING.get(env, {}))


def prediction_table(df: pd.DataFrame, env: str) -> pd.DataFrame:
    """One-step prediction errors (MSE, lower is better) of ``env``'s runs over seeds.

    Rows: methods, in ``ria_core.methods`` order. Columns: ``seeds``, ``test_mean``,
    ``test_std``, ``test_paper`` (the paper's test error, NaN where it has none), ``train_mean``,
    ``train_std``, ``train_paper`` (always NaN: the paper reports no training error). Standard
    deviations are over seeds with ddof=0.
    """
    paper_values = {m: {"test": e} for m, e in paper.PREDICTION_ERROR.get(env, {}).items()}
    columns = {"test": "pred_error_test", "train": "pred_error_train"}
    return _summary(df, env, columns, paper_values)


def _plus_minus(mean: float, std: float, fmt: str) -> str:
    if pd.isna(mean):
        return "n/a"
    return f"{mean:{fmt}} ± {std:{fmt}}"


def as_text(table: pd.DataFrame, fmt: str = ".3f") -> pd.DataFrame:
    """A :func:`study_clustering_table` or :func:`prediction_table` as strings, for reading.

    Rows: one per method with ``"mean ± std"`` cells, each followed by a ``"  paper"`` row with
    the paper's values where the paper has any. Columns: ``seeds`` and one per metric (the
    table's ``NAME_mean`` columns without the suffix). ``fmt`` formats every number.
    """
    names = [c.removesuffix("_mean") for c in table.columns if c.endswith("_mean")]
    index: list[str] = []
    rows: list[dict[str, str]] = []
    for method, r in table.iterrows():
        index.append(str(method))
        ours = {n: _plus_minus(r[f"{n}_mean"], r[f"{n}_std"], fmt) for n in names}
        rows.append({"seeds": str(int(r["seeds"])), **ours})
        theirs = {n: r[f"{n}_paper"] for n in names}
        if any(pd.notna(v) for v in theirs.values()):
            index.append("  paper")
            cells = {n: "" if pd.isna(v) else f"{v:{fmt}}" for n, v in theirs.items()}
            rows.append({"seeds": "", **cells})
    return pd.DataFrame(rows, index=pd.Index(index, name="method"), columns=["seeds", *names])


def verdict(ci_low: float, ci_high: float, higher_is_better: bool, paper_ranks: bool) -> str:
    """Read an interval of ``method - baseline`` differences.

    The first method is better when the interval excludes 0 on its side (above 0 for a score,
    below 0 for an error). Where the paper ranks the pair (``paper_ranks``; always "first
    better") the answer is ``"agrees"``, ``"contradicts"`` or ``"undecided"``; otherwise
    ``"first better"``, ``"second better"`` or ``"undecided"``. NaN bounds are undecided.
    """
    # Flip errors so that a positive difference always favours the first method.
    sign = 1.0 if higher_is_better else -1.0
    low, high = sorted((sign * ci_low, sign * ci_high))
    if low > 0:
        return "agrees" if paper_ranks else "first better"
    if high < 0:
        return "contradicts" if paper_ranks else "second better"
    return "undecided"


def paired_comparisons(
    df: pd.DataFrame,
    env: str,
    pairs: tuple[Pair, ...] = PAIRS,
    level: float = 0.95,
    interval: Literal["t", "bootstrap"] = "t",
    n_resamples: int = 10_000,
    bootstrap_seed: int = 0,
) -> pd.DataFrame:
    """Seed-by-seed comparisons of ``env``'s methods, with intervals and verdicts.

    Runs with the same seed share their data and initial draws, so each pair is compared on
    the seeds both methods have (``ria_core.results.paired_difference``). Pairs with a method
    missing from ``df`` are skipped, and so are metrics that neither has on a shared seed.

    Rows: one per pair (in ``pairs`` order) and metric of :data:`COMPARED` (``ari_train``,
    ``ari_test``, ``ari_both``, ``pred_error_test``, ``pred_error_train``). Columns: ``method``,
    ``baseline``, ``metric``, ``higher_is_better``, ``paper_ranks`` (the paper reports the
    method better), ``n_seeds``, ``seeds`` and ``differences`` (tuples, ``method - baseline``
    per shared seed), ``mean_diff``, ``ci_low`` and ``ci_high`` (the ``level`` interval of the
    mean difference) and ``verdict`` (:func:`verdict`; ``"undecided"`` below :data:`MIN_SEEDS`
    seeds).

    ``interval`` is ``"t"`` (Student's t, :func:`ria_core.results.t_interval`) or
    ``"bootstrap"`` (percentile bootstrap with ``n_resamples`` resamples from
    ``bootstrap_seed``, :func:`ria_core.results.bootstrap_ci`). The default is t: at the few
    seeds of a study the bootstrap interval is too narrow and calls a difference where there
    is none far more often than 1 - ``level``.
    """
    if interval not in INTERVALS:
        raise ValueError(f"unknown interval {interval!r}; allowed: {', '.join(INTERVALS)}")
    columns = [
        "method",
        "baseline",
        "metric",
        "higher_is_better",
        "paper_ranks",
        "n_seeds",
        "seeds",
        "differences",
        "mean_diff",
        "ci_low",
        "ci_high",
        "verdict",
    ]
    sub = _family(df, env)
    present = set(sub["method"]) if not sub.empty else set()
    rows = []
    for pair in pairs:
        if pair.method not in present or pair.baseline not in present:
            continue
        for metric, (column, higher_is_better) in COMPARED.items():
            diff = paired_difference(sub, column, env, pair.method, pair.baseline)
            if diff.empty:
                continue
            d = diff["difference"].to_numpy(dtype=float)
            low, high = (
                t_interval(d, level)
                if interval == "t"
                else bootstrap_ci(d, n_resamples, level, bootstrap_seed)
            )
            enough = len(d) >= MIN_SEEDS
            rows.append(
                {
                    "method": pair.method,
                    "baseline": pair.baseline,
                    "metric": metric,
                    "higher_is_better": higher_is_better,
                    "paper_ranks": pair.paper_ranks,
                    "n_seeds": len(d),
                    "seeds": tuple(int(s) for s in diff["seed"]),
                    "differences": tuple(float(x) for x in d),
                    "mean_diff": float(d.mean()),
                    "ci_low": low,
                    "ci_high": high,
                    "verdict": verdict(low, high, higher_is_better, pair.paper_ranks)
                    if enough
                    else "undecided",
                }
            )
    return pd.DataFrame(rows, columns=columns)


def _curves_figure(curves: pd.DataFrame, env: str) -> Figure:
    methods = _method_order(curves["method"].unique())
    cmap = matplotlib.colormaps["tab10" if len(methods) <= 10 else "tab20"]
    # A bare Figure, not pyplot: the CLI needs no display, and a notebook shows it once.
    fig = Figure(figsize=(11, 4), layout="constrained")
    ari_ax, err_ax = fig.subplots(1, 2)
    handles = {}
    for i, method in enumerate(methods):
        runs = curves[curves["method"] == method]
        colour = cmap(i % cmap.N)
        for ax, column in ((ari_ax, "ari_train"), (err_ax, "pred_error_test")):
            if column not in runs:
                continue
            stats = runs.groupby("steps")[column].agg(["mean", "min", "max"]).dropna()
            if stats.empty:
                continue  # methods without a context have no ARI
            (line,) = ax.plot(stats.index, stats["mean"], color=colour, label=method)
            ax.fill_between(
                stats.index, stats["min"], stats["max"], color=colour, alpha=0.2, linewidth=0
            )
            handles[method] = line
    ari_ax.set(
        xlabel="gradient steps", ylabel="ARI", title="Clustering, training settings (higher better)"
    )
    err_ax.set(
        xlabel="gradient steps",
        ylabel="one-step MSE",
        yscale="log",
        title="Prediction error, test settings (lower better)",
    )
    fig.legend(handles.values(), handles.keys(), loc="outside right upper")
    fig.suptitle(f"{env}: mean over seeds, band from min to max")
    return fig


def plot_curves(folder: str | Path, env: str) -> Figure:
    """Learning curves of ``env``'s runs in ``folder``, from each run's ``curve``.

    Left: ARI of the training settings' contexts; right: one-step test prediction error (log
    scale); both against gradient steps, one line per method (mean over seeds) with a band
    from the smallest to the largest seed. ValueError when no run of ``env`` has a curve.
    """
    curves = _family(load_curves(folder), env)
    if curves.empty:
        raise ValueError(
            f"no learning curve for {env!r} in {folder}: runs record one with curve_points > 0"
        )
    return _curves_figure(curves, env)


def write_curves(folder: str | Path) -> list[Path]:
    """Save :func:`plot_curves` as ``FOLDER/ENV/curves.png`` for every family in ``folder``
    with a curve; returns the paths written (none when no run has a curve)."""
    curves = load_curves(folder)
    paths = []
    for env in sorted(curves["env"].unique()) if not curves.empty else []:
        path = Path(folder) / env / "curves.png"
        with atomic_write(path, "wb") as fh:  # a reader never sees half a figure
            _curves_figure(_family(curves, env), env).savefig(fh, format="png", dpi=120)
        paths.append(path)
    return paths


def _note(text: str) -> str:
    return textwrap.fill(text, width=100)


def _comparisons_text(table: pd.DataFrame) -> str:
    def signed(x: float) -> str:
        return f"{x:+.3g}"

    readable = pd.DataFrame(
        {
            "method": table["method"],
            "baseline": table["baseline"],
            "metric": table["metric"],
            "seeds": table["n_seeds"],
            "per-seed differences": [" ".join(map(signed, d)) for d in table["differences"]],
            "mean": table["mean_diff"].map(signed),
            "95% interval": [
                f"[{signed(lo)}, {signed(hi)}]"
                for lo, hi in zip(table["ci_low"], table["ci_high"], strict=True)
            ],
            "verdict": table["verdict"],
        }
    )
    return readable.to_string(index=False)


def _family_report(df: pd.DataFrame, env: str, interval: Literal["t", "bootstrap"]) -> str:
    sub = _family(df, env)
    scales = ", ".join(sorted(map(str, sub["scale"].unique())))
    runs = f"{len(sub)} run" + ("s" if len(sub) != 1 else "")
    parts = [f"=== {env}: {runs}, scale {scales} ==="]

    parts.append(
        "The paper does not state which settings it clustered: its values stand beside all three.\n"
        + _note(
            "Clustering of the contexts z_hat by K-means against the true settings (higher is "
            "better): mean ± std over seeds (ddof=0), seeds = runs with an analysis.json, the "
            "paper's value in the 'paper' row below ours. The paper's homogeneity holds only 0 "
            "or 1 and is unreliable."
        )
    )
    for split, description in SPLITS.items():
        table = study_clustering_table(df, env, split)
        body = (
            as_text(table).rename(columns=CLUSTER_METRICS).to_string()
            if not table.empty
            else "(no clustering scores: no run has an analysis.json with them)"
        )
        parts.append(f"Clustering, {description}\n{body}")

    parts.append(
        _note(
            "One-step prediction error (MSE on held-out transitions, lower is better): mean ± "
            "std over seeds (ddof=0). The paper gives the test error only, in a space it does "
            "not define: compare the order of methods, not the scale."
        )
        + "\n"
        + as_text(prediction_table(df, env), ".3g").to_string()
    )

    comparisons = paired_comparisons(df, env, interval=interval)
    how = (
        "Student-t interval (mean ± t * s / sqrt(n), n - 1 degrees of freedom, over the "
        "per-seed differences)"
        if interval == "t"
        else "percentile bootstrap interval (10,000 resamples of the per-seed differences, "
        "seed 0; too narrow at a few seeds: it calls a difference between two identical "
        "methods far more often than 5% of the time)"
    )
    parts.append(
        _note(
            f"Paired comparisons: method - baseline per shared seed, the mean and its 95% {how}. "
            "ARI: higher is better; prediction error: lower is better. Verdict: "
            "'agrees'/'contradicts' where the paper ranks the method first, else which is "
            "better; 'undecided' when the interval contains 0."
        )
        + "\n"
        + (
            _comparisons_text(comparisons)
            if not comparisons.empty
            else "(no compared pair has both its methods here)"
        )
    )
    return "\n\n".join(parts)


def format_report(folder: str | Path, interval: Literal["t", "bootstrap"] = "t") -> str:
    """The text of ``ria report FOLDER``: per family, the clustering tables (training, test,
    pooled settings), the prediction-error table and the paired comparisons (with ``interval``
    intervals, see :func:`paired_comparisons`).

    ValueError naming the folder when it holds no ``ENV/METHOD/seedN/metrics.json`` run.
    """
    df = load_results(folder)
    if df.empty:
        raise ValueError(
            f"no runs in {folder}: expected ENV/METHOD/seedN/metrics.json (a `ria sweep` output)"
        )
    parts = [f"{len(df)} runs in {folder}"]
    parts += [_family_report(df, env, interval) for env in sorted(df["env"].unique())]
    return "\n\n\n".join(parts)
