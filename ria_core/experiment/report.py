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
from collections.abc import Callable
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ria_core import paper
from ria_core.analysis.clustering import METRIC_TITLES
from ria_core.analysis.plots import method_colors
from ria_core.experiment.control import control_text, pairing_text, read_control
from ria_core.experiment.results import (
    ESTIMATE_POINTS,
    bootstrap_ci,
    holm_adjusted,
    holm_levels,
    load_curves,
    load_estimates,
    load_results,
    load_return_curves,
    load_setting_errors,
    load_setting_returns,
    mean_std_table,
    paired_difference,
    t_interval,
    t_p_value,
    with_paper,
)
from ria_core.experiment.run_folder import CURVES_FIGURE, RETURNS_FIGURE
from ria_core.files import atomic_write
from ria_core.method.methods import METHODS

CLUSTER_METRICS: dict[str, str] = METRIC_TITLES
"""Clustering scores (keys of ``analysis.json``) -> column titles, in the paper's order
(:data:`ria_core.analysis.clustering.SCORES`)."""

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

MEASURED: dict[str, tuple[str, bool]] = {
    "knn_train": ("knn_train", True),
    "knn_test": ("knn_test", True),
    "ari_train": ("ari_train", True),
    "ari_test": ("ari_test", True),
    "pred_error_norm_test": ("pred_error_norm_test", False),
}
"""The compared measures of a ``balanced`` study (columns of
:func:`ria_core.experiment.results.load_estimates`, each the mean over a run's last curve points):
the primary measure (kNN accuracy) and the paper's ARI on the training and the test
settings, and the test prediction error in the model's normalised space. With the three
pairs the paper ranks they make the family of 15 comparisons that Holm's correction covers."""

MEASURED_NAMES: dict[str, str] = {
    "knn_train": "kNN accuracy, training settings",
    "knn_test": "kNN accuracy, test settings",
    "ari_train": "ARI, training settings",
    "ari_test": "ARI, test settings",
    "pred_error_norm_test": "test prediction error (normalised)",
}
"""How tables and sentences name the measures of :data:`MEASURED`."""


def measured_table(estimates: pd.DataFrame, env: str) -> pd.DataFrame:
    """The measures of :data:`MEASURED` (rows, named by :data:`MEASURED_NAMES`) per method
    (columns), each cell ``"mean ± std"`` over seeds of ``estimates`` (``load_estimates``), or
    ``"—"`` where a method has no value (PETS has no context to cluster)."""
    return pd.concat(
        {
            MEASURED_NAMES[m]: mean_std_table(estimates, column, env, digits=4)
            .drop(columns="seeds")
            .apply(
                lambda r: "—" if pd.isna(r["mean"]) else f"{r['mean']:.3g} ± {r['std']:.2g}",
                axis=1,
            )
            for m, (column, _) in MEASURED.items()
        },
        axis=1,
    ).T


RETURN_PAIRS: tuple[Pair, ...] = (
    Pair("ria", "no_intervention", True),
    Pair("ria", "cadm", True),
    Pair("ria", "tmcl", True),
    Pair("ria", "tmcl_no_adapt", True),
    Pair("ria", "pets", True),
    Pair("ria", "true_label", False),
)
"""The comparisons of zero-shot test returns: the paper reports RIA above its
no-intervention ablation, CaDM, TMCL (with and without its adaptation) and PETS (Table 1 and
Figure 4), and "comparable" to the true-label oracle, which it does not rank."""

RETURNED: dict[str, tuple[str, bool]] = {"test_return": ("test_return", True)}
"""The measure of the return comparisons: a run's mean zero-shot return over its test
episodes (higher is better)."""

INTERVALS = ("t", "bootstrap")
CORRECTIONS = ("holm", "none")
"""Allowed ``correction`` values of :func:`paired_comparisons`."""
"""Allowed ``interval`` values of :func:`paired_comparisons`."""
MIN_SEEDS = 2
"""Fewest shared seeds for a verdict: one seed has no spread to make an interval from."""


def _method_order(methods: list[str] | np.ndarray) -> list[str]:
    # The order of ria_core.method.methods (RIA first, then its baselines and ablations), so every
    # table and figure lists the methods the same way; unknown names go last.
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

    ``df`` is :func:`ria_core.experiment.results.load_results`'s table; ``split`` is ``"train"``,
    ``"test"`` or ``"both"`` (the two pooled), the settings whose contexts were clustered. The
    paper does not say which it used, so its values stand beside each. (For one run's scores,
    laid out the same way, see :func:`ria_core.analysis.clustering_table`.)

    Rows: the methods with an ``analysis.json`` (not ``pets``), in ``ria_core.method.methods``
    order. Columns: ``seeds`` (runs with scores), then for each metric of :data:`CLUSTER_METRICS`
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

    Rows: methods, in ``ria_core.method.methods`` order. Columns: ``seeds``, ``test_mean``,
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
    metrics: dict[str, tuple[str, bool]] | None = None,
    digests: pd.DataFrame | None = None,
    correction: Literal["holm", "none"] = "holm",
) -> pd.DataFrame:
    """Seed-by-seed comparisons of ``env``'s methods, with intervals and verdicts.

    Runs with the same seed share their data and initial draws, so each pair is compared on
    the seeds both methods have (``ria_core.experiment.results.paired_difference``). Pairs with a
    method missing from ``df`` are skipped, and so are metrics that neither has on a shared seed.

    Rows: one per pair (in ``pairs`` order) and metric of :data:`COMPARED` (``ari_train``,
    ``ari_test``, ``ari_both``, ``pred_error_test``, ``pred_error_train``). Columns: ``method``,
    ``baseline``, ``metric``, ``higher_is_better``, ``paper_ranks`` (the paper reports the
    method better), ``n_seeds``, ``seeds`` and ``differences`` (tuples, ``method - baseline``
    per shared seed), ``mean_diff``, ``ci_low`` and ``ci_high`` (the ``level`` interval of the
    mean difference) and ``verdict`` (:func:`verdict`; ``"undecided"`` below :data:`MIN_SEEDS`
    seeds).

    ``interval`` is ``"t"`` (Student's t, :func:`ria_core.experiment.results.t_interval`) or
    ``"bootstrap"`` (percentile bootstrap with ``n_resamples`` resamples from
    ``bootstrap_seed``, :func:`ria_core.experiment.results.bootstrap_ci`). The default is t: at the
    few seeds of a study the bootstrap interval is too narrow and calls a difference where there
    is none far more often than 1 - ``level``.

    ``metrics`` (default :data:`COMPARED`) maps each compared metric to ``(column of df,
    higher is better)``: :data:`MEASURED` for a ``balanced`` study read through
    :func:`ria_core.experiment.results.load_estimates`.

    Corrected for multiplicity (t intervals only): the rows of the pairs the paper ranks form
    one family, the other rows another; within each, Holm's step-down correction
    (:func:`ria_core.experiment.results.holm_levels`) gives each row the level of its
    ``ci_low_corrected``/``ci_high_corrected`` interval, and ``verdict`` is read from that
    interval (``verdict_raw`` from the uncorrected one). ``p_value`` and ``p_holm`` are the
    t-test's raw and Holm-adjusted p-values. ``correction="none"`` leaves ``verdict`` the
    uncorrected one (the corrected columns are still filled).

    ``digests``: ``load_results``'s ``env, method, seed, data_digest, collect`` columns; then
    ``unpaired_seeds`` lists the shared seeds whose two runs collected with random actions
    (so should share their data) but did not train on the same data.
    """
    if interval not in INTERVALS:
        raise ValueError(f"unknown interval {interval!r}; allowed: {', '.join(INTERVALS)}")
    if correction not in CORRECTIONS:
        raise ValueError(f"unknown correction {correction!r}; allowed: {', '.join(CORRECTIONS)}")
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
        "p_value",
        "p_holm",
        "level_corrected",
        "ci_low_corrected",
        "ci_high_corrected",
        "verdict_raw",
        "unpaired_seeds",
    ]
    metrics = COMPARED if metrics is None else metrics
    sub = _family(df, env)
    present = set(sub["method"]) if not sub.empty else set()
    rows = []
    for pair in pairs:
        if pair.method not in present or pair.baseline not in present:
            continue
        for metric, (column, higher_is_better) in metrics.items():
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
                    "p_value": t_p_value(d) if enough and interval == "t" else np.nan,
                    "unpaired_seeds": _unpaired(digests, env, pair, diff["seed"]),
                }
            )
    table = pd.DataFrame(rows, columns=columns)
    table["verdict_raw"] = table["verdict"]
    for ranked in (True, False):
        family = table.index[table["paper_ranks"] == ranked]
        if len(family) == 0:
            continue
        p = table.loc[family, "p_value"].to_numpy(dtype=float)
        table.loc[family, "p_holm"] = holm_adjusted(p)
        table.loc[family, "level_corrected"] = holm_levels(p, 1 - level)
    for i, r in table.iterrows():
        if pd.isna(r["level_corrected"]):
            continue
        low, high = t_interval(np.asarray(r["differences"]), float(r["level_corrected"]))
        table.at[i, "ci_low_corrected"], table.at[i, "ci_high_corrected"] = low, high
        if correction == "holm":
            table.at[i, "verdict"] = verdict(low, high, r["higher_is_better"], r["paper_ranks"])
    return table


DIGEST_COLUMNS = ["env", "method", "seed", "data_digest", "collect"]
"""The columns of ``load_results`` that :func:`paired_comparisons` checks the pairing with."""


def measured_comparisons(
    estimates: pd.DataFrame, runs: pd.DataFrame, env: str, pairs: tuple[Pair, ...] = PAIRS
) -> pd.DataFrame:
    """:func:`paired_comparisons` of a ``balanced`` study: the measures of :data:`MEASURED`
    read from ``estimates`` (``load_estimates``), each pair's data checked against ``runs``
    (``load_results``), Holm-corrected within each family of ``pairs``."""
    digests = runs[DIGEST_COLUMNS] if not runs.empty else None
    return paired_comparisons(estimates, env, pairs=pairs, metrics=MEASURED, digests=digests)


def _unpaired(digests: pd.DataFrame | None, env: str, pair: Pair, seeds) -> tuple[int, ...]:
    """Seeds (of ``seeds``) where both runs of ``pair`` collected with random actions (or
    trained on the shared dataset) but their data digests differ: a "paired" difference there
    is not paired."""
    if digests is None or digests.empty or "data_digest" not in digests:
        return ()
    sub = digests[digests["env"] == env].set_index(["method", "seed"])
    bad = []
    for seed in seeds:
        try:
            a, b = sub.loc[(pair.method, int(seed))], sub.loc[(pair.baseline, int(seed))]
        except KeyError:
            continue
        # Random-action and shared-data runs of one seed train on the same data by design.
        fixed = ("random", "shared")
        random = a["collect"] in fixed and b["collect"] in fixed
        known = isinstance(a["data_digest"], str) and isinstance(b["data_digest"], str)
        if random and known and a["data_digest"] != b["data_digest"]:
            bad.append(int(seed))
    return tuple(bad)


def _curves_figure(curves: pd.DataFrame, env: str) -> Figure:
    methods = _method_order(curves["method"].unique())
    colours = method_colors(methods)  # the book's one colour per method
    # A bare Figure, not pyplot: the CLI needs no display, and a notebook shows it once.
    fig = Figure(figsize=(11, 4), layout="constrained")
    ari_ax, err_ax = fig.subplots(1, 2)
    handles = {}
    for method in methods:
        runs = curves[curves["method"] == method]
        colour = colours[method]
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
    return _write_per_family(folder, load_curves(folder), _curves_figure, CURVES_FIGURE)


def _write_per_family(
    folder: str | Path, curves: pd.DataFrame, figure: Callable, name: str
) -> list[Path]:
    """Save ``figure(family's rows, env)`` as ``FOLDER/ENV/name`` for every family in
    ``curves``; returns the paths written."""
    paths = []
    for env in sorted(curves["env"].unique()) if not curves.empty else []:
        path = Path(folder) / env / name
        with atomic_write(path, "wb") as fh:  # a reader never sees half a figure
            figure(_family(curves, env), env).savefig(fh, format="png", dpi=120)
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
    parts.extend(
        f"Clustering, {SPLITS[split]}\n"
        + (body or "(no clustering scores: no run has an analysis.json with them)")
        for split, body in _clustering_texts(df, env).items()
    )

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


def _clustering_texts(df: pd.DataFrame, env: str) -> dict[str, str]:
    """Per split of :data:`SPLITS`, :func:`study_clustering_table` as text ("" where no run
    has scores)."""
    texts = {}
    for split in SPLITS:
        table = study_clustering_table(df, env, split)
        texts[split] = (
            "" if table.empty else as_text(table).rename(columns=CLUSTER_METRICS).to_string()
        )
    return texts


def _measured_table(estimates: pd.DataFrame, env: str, columns: dict[str, str]) -> str:
    sub = _family(estimates, env)
    rows = {}
    for method in _method_order(sub["method"].unique()):
        runs = sub[sub["method"] == method]
        cells = {"seeds": str(len(runs))}
        for name, col in columns.items():
            v = runs[col].dropna()
            cells[name] = "n/a" if v.empty else _plus_minus(v.mean(), v.std(ddof=0), ".3g")
        if all(cells[n] == "n/a" for n in columns):
            continue
        rows[method] = cells
    return pd.DataFrame.from_dict(rows, orient="index").to_string() if rows else "(none)"


def _converged_text(estimates: pd.DataFrame, env: str) -> str:
    sub = _family(estimates, env)
    parts = []
    for col in ("knn_train", "pred_error_norm_test"):
        flags = sub[f"converged_{col}"].dropna()
        if not flags.empty:
            parts.append(f"{col}: {int(flags.sum())} of {len(flags)} runs")
    return "; ".join(parts) if parts else "(no curves)"


def _setting_table(folder: str | Path, env: str, split: str = "test") -> str:
    errors = load_setting_errors(folder)
    if errors.empty:
        return "(no per-setting errors: runs of the legacy measurement)"
    sub = errors[(errors["env"] == env) & (errors["split"] == split)]
    if sub.empty:
        return "(none)"
    table = sub.pivot_table(index="setting", columns="method", values="normalised", aggfunc="mean")
    table = table[_method_order(list(table.columns))]
    from ria_core.envs import get_family

    settings = get_family(env).settings(split)
    table.index = [" ".join(f"{v:g}" for v in settings[i].values()) for i in table.index]
    table.index.name = " ".join(settings[0])
    return table.to_string(float_format=lambda x: f"{x:.3g}")


def _provenance_text(sub: pd.DataFrame) -> str:
    commits = sorted(set(sub["commit"].dropna()) | set())
    legacy = int(sub["commit"].isna().sum())
    text = f"commits: {', '.join(c[:10] for c in commits) or 'none recorded'}"
    if legacy:
        text += f" (+ {legacy} runs without a recorded commit)"
    dirty = int((sub["clean"] == False).sum())  # noqa: E712 (None means unknown)
    if dirty:
        text += f"; {dirty} runs from a tree with uncommitted changes"
    return text


def _corrected_text(table: pd.DataFrame) -> str:
    def signed(x: float) -> str:
        return "n/a" if pd.isna(x) else f"{x:+.3g}"

    readable = pd.DataFrame(
        {
            "method": table["method"],
            "baseline": table["baseline"],
            "metric": table["metric"],
            "seeds": table["n_seeds"],
            "mean": table["mean_diff"].map(signed),
            "95% interval": [
                f"[{signed(lo)}, {signed(hi)}]"
                for lo, hi in zip(table["ci_low"], table["ci_high"], strict=True)
            ],
            "Holm interval": [
                f"[{signed(lo)}, {signed(hi)}]"
                for lo, hi in zip(
                    table["ci_low_corrected"], table["ci_high_corrected"], strict=True
                )
            ],
            "p (Holm)": table["p_holm"].map(lambda p: "n/a" if pd.isna(p) else f"{p:.3g}"),
            "verdict": table["verdict"],
            "uncorrected": table["verdict_raw"],
        }
    )
    unpaired = [
        f"{r.method} vs {r.baseline}: seeds {', '.join(map(str, r.unpaired_seeds))}"
        for r in table.itertuples()
        if r.unpaired_seeds
    ]
    note = (
        "\nNOT PAIRED (trained on different data): " + "; ".join(sorted(set(unpaired)))
        if unpaired
        else ""
    )
    return readable.to_string(index=False) + note


def _measured_report(
    folder: str | Path, df: pd.DataFrame, estimates: pd.DataFrame, env: str, read_at: str | int
) -> str:
    """The ``balanced`` measurement's part of a family's report."""
    sub = _family(df, env)
    parts = [f"Provenance: {_provenance_text(sub)}."]
    how = (
        f"the mean over each run's last {ESTIMATE_POINTS} learning-curve points"
        if read_at == "estimate"
        else ("each run's final step" if read_at == "final" else f"step {read_at}")
    )
    parts.append(
        _note(
            "Primary measure: leave-one-trajectory-out 5-nearest-neighbour accuracy of the "
            f"setting from z_hat (chance: one over the number of settings), read as {how}; "
            "mean ± std over seeds. ARI: K-means with many restarts, the same reading."
        )
        + "\n"
        + _measured_table(
            estimates,
            env,
            {
                "kNN train": "knn_train",
                "kNN test": "knn_test",
                "kNN pooled": "knn_both",
                "ARI train": "ari_train",
                "ARI test": "ari_test",
            },
        )
    )
    chance = {
        k: sub[f"chance_{k}"].dropna().iloc[0]
        for k in ("train", "test", "both")
        if f"chance_{k}" in sub and not sub[f"chance_{k}"].dropna().empty
    }
    if chance:
        parts.append("kNN chance level: " + ", ".join(f"{k} {v:.3f}" for k, v in chance.items()))
    spread_cols = {f"ARI {s} near-tie min": f"cluster_{s}_ari_min" for s in ("train", "test")} | {
        f"ARI {s} near-tie max": f"cluster_{s}_ari_max" for s in ("train", "test")
    }
    present = {k: v for k, v in spread_cols.items() if v in sub}
    if present:
        parts.append(
            _note(
                "The final step's ARI over K-means solutions within 2% of the best inertia "
                "(how far a choice between near-ties moves it), mean over seeds:"
            )
            + "\n"
            + _family(df, env)
            .groupby("method")[list(present.values())]
            .mean()
            .rename(columns={v: k for k, v in present.items()})
            .round(3)
            .to_string()
        )
    scored = {split: body for split, body in _clustering_texts(df, env).items() if body}
    if scored:
        parts.append(
            _note(
                "The paper's five clustering metrics of K-means (the best of its restarts) at "
                "each run's final step, beside the measures above: mean ± std over seeds "
                "(ddof=0), the paper's value in the 'paper' row below ours (it does not say "
                "which settings it clustered; its homogeneity holds only 0 or 1 and is "
                "unreliable)."
            )
            + "".join(f"\n\nClustering, {SPLITS[split]}\n{body}" for split, body in scored.items())
        )
    parts.append(
        _note(
            "Prediction errors on held-out random-action episodes of every setting (the same "
            "number per setting), mean ± std over seeds of each run's mean and median "
            "one-step error, raw (observation space) and normalised (the model's target space):"
        )
        + "\n"
        + _measured_table(
            df.assign(env=df["env"]),
            env,
            {
                "test raw mean": "pred_raw_test_mean",
                "test raw median": "pred_raw_test_median",
                "test norm mean": "pred_normalised_test_mean",
                "test norm median": "pred_normalised_test_median",
                "train norm mean": "pred_normalised_train_mean",
            },
        )
    )
    parts.append(
        "Normalised one-step test error per test setting (mean over seeds):\n"
        + _setting_table(folder, env, "test")
    )
    parts.append(
        _note(
            "Converged (the measure moved by less than 5% over the last 20% of the steps): "
            + _converged_text(estimates, env)
        )
    )
    comparisons = measured_comparisons(estimates, sub, env)
    parts.append(
        _note(
            "Paired comparisons (method - baseline per shared seed) of the measures above: the "
            "95% Student-t interval, and the interval at the level Holm's correction gives it "
            "within its family (the pairs the paper ranks; the others), over which the "
            "verdict is read. kNN and ARI: higher is better; error: lower is better."
        )
        + "\n"
        + (_corrected_text(comparisons) if not comparisons.empty else "(no compared pair)")
    )
    return "\n\n".join(parts)


def returns_table(df: pd.DataFrame, env: str) -> pd.DataFrame:
    """The paper's Table 1 for ``env``: per method, the mean and std over seeds (ddof=0) of
    each run's mean zero-shot test return, the seed count, and the paper's figure where it
    gives one (``paper.TEST_RETURNS``), methods in the study's order. A method with one seed
    has no spread to show: its std is NaN, not 0."""
    table = mean_std_table(df, "test_return", env, digits=1)
    if table.empty:
        return table
    table.loc[table["seeds"] < 2, "std"] = np.nan
    table = with_paper(table, paper.TEST_RETURNS.get(env, {}))
    return table.loc[_method_order(list(table.index))]


def setting_returns_table(folder: str | Path, env: str) -> pd.DataFrame:
    """Mean zero-shot return over seeds per test setting (rows, labelled by their parameter
    values) and method (columns): where a method wins or loses."""
    returns = load_setting_returns(folder)
    if returns.empty or env not in set(returns["env"]):
        return pd.DataFrame()
    sub = returns[returns["env"] == env]
    table = sub.pivot_table(index="setting", columns="method", values="test_return")
    table = table[_method_order(list(table.columns))]
    from ria_core.envs import get_family

    settings = get_family(env).settings("test")
    table.index = [" ".join(f"{v:g}" for v in settings[i].values()) for i in table.index]
    table.index.name = " ".join(settings[0])
    return table


def return_group_names(env: str) -> dict[str, str]:
    """``{"group_G": "mass 0.2-0.4, length 1.6-1.8", ...}``: each test group of ``env``
    (``Family.test_groups``) named by the range of each parameter over its settings."""
    from ria_core.envs import get_family

    family = get_family(env)
    settings = family.settings("test")
    names = {}
    for g, members in enumerate(family.test_groups):
        ranges = []
        for param in family.param_names:
            values = sorted({settings[i][param] for i in members})
            span = f"{values[0]:g}" if len(values) == 1 else f"{values[0]:g}-{values[-1]:g}"
            ranges.append(f"{param} {span}")
        names[f"group_{g}"] = ", ".join(ranges)
    return names


def _per_group(rows: pd.DataFrame, env: str, value: str) -> pd.DataFrame:
    """``rows`` (one per run and test setting: ``env``, ``method``, ``seed``, ``setting`` and
    ``value``) averaged per run over each test group's settings present: one row per run
    with ``env``, ``method``, ``seed`` and a ``group_G`` column per group."""
    from ria_core.envs import get_family

    if rows.empty or env not in set(rows["env"]):
        return pd.DataFrame(columns=["env", "method", "seed"])
    sub = rows[rows["env"] == env].copy()
    group_of = {s: g for g, members in enumerate(get_family(env).test_groups) for s in members}
    sub["group"] = sub["setting"].map(group_of).map("group_{}".format)
    wide = sub.pivot_table(
        index=["env", "method", "seed"], columns="group", values=value, aggfunc="mean"
    )
    wide.columns.name = None
    return wide.reset_index()


def group_returns(folder: str | Path, env: str) -> pd.DataFrame:
    """One row per run of ``env`` with returns: ``env``, ``method``, ``seed`` and, per test
    group ``G`` with an evaluated setting, ``group_G``, the mean return over the group's
    evaluated settings (:func:`return_group_names` says which settings a group holds)."""
    return _per_group(load_setting_returns(folder), env, "test_return")


def group_errors(folder: str | Path, env: str, space: str = "normalised") -> pd.DataFrame:
    """:func:`group_returns`'s layout for the one-step test prediction error in ``space``
    (``"normalised"`` or ``"raw"``), each group's the mean over its settings' errors."""
    if space not in ("normalised", "raw"):
        raise ValueError(f"unknown error space {space!r}; allowed: normalised, raw")
    errors = load_setting_errors(folder)
    if not errors.empty:
        errors = errors[errors["split"] == "test"]
    return _per_group(errors, env, space)


def group_return_comparisons(folder: str | Path, env: str) -> pd.DataFrame:
    """:func:`paired_comparisons` of :data:`RETURN_PAIRS` per test group (:func:`group_returns`,
    one ``metric`` per group), raw 95% intervals only: a look at where one method wins and the
    other loses, read after the table, so it decides nothing (``correction="none"``)."""
    wide = group_returns(folder, env)
    metrics = {c: (c, True) for c in wide.columns if c.startswith("group_")}
    if not metrics:
        return pd.DataFrame()
    return paired_comparisons(wide, env, pairs=RETURN_PAIRS, metrics=metrics, correction="none")


def return_comparisons(df: pd.DataFrame, env: str) -> pd.DataFrame:
    """The paired comparisons of :data:`RETURN_PAIRS` on test return (:func:`paired_comparisons`
    with Holm's correction over the pairs the paper ranks)."""
    return paired_comparisons(df, env, pairs=RETURN_PAIRS, metrics=RETURNED)


def _curve_points_text(curves: pd.DataFrame) -> str:
    """What a point of the return curves is: the mean over seeds (or one seed's return), and
    on how many settings."""
    seeds = curves.groupby("method")["seed"].nunique()
    if seeds.max() == 1:
        text = "one seed per method"
    else:
        text = "mean over seeds (band: min to max)"
    if "settings" in curves and curves["settings"].notna().any():
        counts = sorted({int(n) for n in curves["settings"].dropna()})
        text += f"; each point on {' or '.join(map(str, counts))} test settings"
    return text


def _return_curves_figure(curves: pd.DataFrame, env: str) -> Figure:
    methods = _method_order(curves["method"].unique())
    colours = method_colors(methods)  # the book's one colour per method
    fig = Figure(figsize=(7.5, 4), layout="constrained")
    ax = fig.subplots()
    for method in methods:
        stats = (
            curves[curves["method"] == method]
            .groupby("iteration")["test_return"]
            .agg(["mean", "min", "max"])
        )
        colour = colours[method]
        ax.plot(stats.index, stats["mean"], color=colour, marker="o", ms=3, label=method)
        ax.fill_between(
            stats.index, stats["min"], stats["max"], color=colour, alpha=0.2, linewidth=0
        )
    ax.set(
        xlabel="iteration of Algorithm 1 (0: random-action data only)",
        ylabel="test return (higher is better)",
        title=f"{env}: zero-shot test return after each iteration\n" + _curve_points_text(curves),
    )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # iterations are whole numbers
    ax.legend(loc="lower right", fontsize="small")
    return fig


PLATEAU_TOLERANCE = 0.1
"""The returns protocol's rule (fixed before its pilot ran): a curve has reached its plateau at
the first iteration from which every point lies within this fraction of the best point's
magnitude below the best."""


def iterations_to_plateau(
    returns: list[float] | np.ndarray, tolerance: float = PLATEAU_TOLERANCE
) -> tuple[int | None, bool]:
    """The iteration count a return curve asks for, by the rule of :data:`PLATEAU_TOLERANCE`.

    ``returns`` are the test returns after iterations 0, 1, ... Returns ``(n, still_rising)``:
    ``n`` the smallest number of iterations after which the curve stays within ``tolerance``
    times ``|best|`` of its best point (None when it falls out of that band again after
    reaching it), and ``still_rising`` whether the best point is the last one, in which case
    ``n`` is only a lower bound: a longer run might climb further.
    """
    values = np.asarray(returns, dtype=float)
    if values.ndim != 1 or len(values) == 0 or not np.isfinite(values).all():
        raise ValueError(f"returns must be a non-empty list of finite numbers, got {returns!r}")
    if not 0 <= tolerance < 1:
        raise ValueError(f"tolerance must be in [0, 1), got {tolerance!r}")
    best = values.max()
    inside = values >= best - tolerance * abs(best)
    still_rising = bool(values.argmax() == len(values) - 1)
    if not inside[-1]:
        return None, still_rising
    outside = np.flatnonzero(~inside)
    first = 0 if len(outside) == 0 else int(outside[-1]) + 1
    return first + 1, still_rising


def plot_return_curves(folder: str | Path, env: str) -> Figure:
    """Test return against iteration (the paper's Figure 4) for ``env``'s runs in ``folder``:
    one line per method, the mean over seeds, with a band from the smallest to the largest
    seed. ValueError when no run of ``env`` recorded a return curve."""
    curves = _family(load_return_curves(folder), env)
    if curves.empty:
        raise ValueError(
            f"no return curve for {env!r} in {folder}: runs record one with return_curve=True"
        )
    return _return_curves_figure(curves, env)


def write_return_curves(folder: str | Path) -> list[Path]:
    """Save :func:`plot_return_curves` as ``FOLDER/ENV/returns.png`` for every family with a
    return curve; returns the paths written."""
    return _write_per_family(
        folder, load_return_curves(folder), _return_curves_figure, RETURNS_FIGURE
    )


def _returns_report(folder: str | Path, df: pd.DataFrame, env: str) -> str:
    """The zero-shot returns part of a family's report (runs with ``eval_returns``)."""
    table = returns_table(df, env)
    parts = [
        _note(
            "Zero-shot test returns (the paper's Table 1): each run's mean return over its test "
            "episodes, mean ± std over seeds (ddof=0), the paper's figure beside ours."
        )
        + "\n"
        + table.to_string(float_format=lambda x: f"{x:.1f}")
    ]
    settings = setting_returns_table(folder, env)
    if not settings.empty:
        parts.append(
            "Test return per test setting (mean over seeds):\n"
            + settings.to_string(float_format=lambda x: f"{x:.0f}")
        )
    control = read_control(df, env)
    pairing = pairing_text(df, env)
    if pairing:
        parts.append(pairing)
    parts.append(control_text(df, env))
    comparisons = return_comparisons(df, env)
    unread = (
        " The known-parameters control does not hold here, so these verdicts are printed, "
        "not read (results/control_rule.md)."
        if control.stored and not control.holds
        else ""
    )
    parts.append(
        _note(
            "Paired comparisons of test return (method - baseline per shared seed, higher is "
            "better): the 95% Student-t interval and the Holm-corrected one over the pairs "
            "the paper ranks, from which the verdict is read. The paper calls RIA and the "
            "true-label oracle comparable and does not rank them." + unread
        )
        + "\n"
        + (_corrected_text(comparisons) if not comparisons.empty else "(no compared pair)")
    )
    groups = group_return_comparisons(folder, env)
    if not groups.empty:
        names = return_group_names(env)
        view = groups.assign(group=groups["metric"].map(names))
        view = view[["method", "baseline", "group", "n_seeds", "mean_diff", "ci_low", "ci_high"]]
        parts.append(
            _note(
                "The same differences per test group (the mean over its settings): raw 95% "
                "intervals only, a look at where each method wins or loses, not a verdict."
            )
            + "\n"
            + view.to_string(index=False, float_format=lambda x: f"{x:+.0f}")
        )
    return "\n\n".join(parts)


def format_report(
    folder: str | Path,
    interval: Literal["t", "bootstrap"] = "t",
    read_at: str | int = "estimate",
) -> str:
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
    estimates = load_estimates(folder, read_at=read_at)
    for env in sorted(df["env"].unique()):
        sub = _family(df, env)
        if (sub["measurement"] == "balanced").all() and not _family(estimates, env).empty:
            scales = ", ".join(sorted(sub["scale"].unique()))
            head = f"=== {env}: {len(sub)} runs, scale {scales} ==="
            parts.append(head + "\n\n" + _measured_report(folder, df, estimates, env, read_at))
        else:
            parts.append(_family_report(df, env, interval))
        if sub["test_return"].notna().any():
            parts.append(f"=== {env}: zero-shot returns ===\n\n" + _returns_report(folder, df, env))
    return "\n\n\n".join(parts)
