"""Read a folder of run results (``ria sweep`` output) into tables beside the paper's numbers.

The folder holds ``ENV/METHOD/seedN/`` run folders; each contributes its ``metrics.json`` and,
when ``ria analyse`` ran on it, its ``analysis.json``. Results folders are committed without the
checkpoints (``model.pt``, ``data.npz``), which ``git`` ignores there.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from ria_core import paper
from ria_core.experiment.run_folder import (
    LOSSES,
    METRICS,
    RUN_GLOB,
    metrics_row,
    read_metrics,
    run_key,
)


def _metrics_files(folder: str | Path) -> list[Path]:
    return sorted(Path(folder).glob(f"{RUN_GLOB}/{METRICS}"))


def load_results(folder: str | Path) -> pd.DataFrame:
    """One row per run: env, method, seed, scale, test return, prediction errors, clustering.

    Clustering columns come from ``analysis.json`` (absent for methods without a context, so
    NaN there): ``cluster_<metric>`` for the pooled train and test settings,
    ``cluster_train_<metric>`` and ``cluster_test_<metric>`` for each alone; ``w_auroc`` and
    ``head_auroc``, how well the similarity w and the relational head tell same-environment
    pairs from different ones (NaN without a head). Empty DataFrame when the folder holds no
    run; :class:`ria_core.files.DamagedRunError` (one line naming the file) when a run's JSON
    is truncated or corrupted.
    """
    return pd.DataFrame([metrics_row(path.parent) for path in _metrics_files(folder)])


def load_curves(folder: str | Path) -> pd.DataFrame:
    """One row per learning-curve point of every run: ``env``, ``method``, ``seed``, then the
    curve's columns (``steps``, ``ari_train``, ``ari_test``, ``ari_both``, ``pred_error_train``,
    ``pred_error_test``; see ``ria_core.experiment.curve``).

    Runs without a curve (written before curves were recorded, or with ``curve_points=0``)
    contribute no rows; empty DataFrame when no run has one.
    """
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_metrics(metrics_path.parent)
        for point in m.get("curve") or []:
            rows.append({"env": m["env"], "method": m["method"], "seed": m["seed"], **point})
    return pd.DataFrame(rows)


def mean_std_table(df: pd.DataFrame, column: str, env: str, digits: int = 3) -> pd.DataFrame:
    """``method`` rows with the mean, std and count over seeds of ``column`` for ``env``."""
    if df.empty or column not in df:
        return pd.DataFrame(columns=["mean", "std", "seeds"])
    sub = df[df["env"] == env]
    if sub.empty:
        return pd.DataFrame(columns=["mean", "std", "seeds"])
    g = sub.groupby("method")[column]
    out = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=0), "seeds": g.count()})
    return out.round(digits)


def with_paper(table: pd.DataFrame, paper_values: dict[str, float]) -> pd.DataFrame:
    """Add a ``paper`` column (our method names mapped with ``paper.METHOD_NAMES``)."""
    out = table.copy()
    out["paper"] = [
        paper_values.get(paper.METHOD_NAMES.get(method, method), np.nan) for method in out.index
    ]
    return out


def paired_difference(
    df: pd.DataFrame, column: str, env: str, method: str, baseline: str
) -> pd.DataFrame:
    """Per-seed ``method - baseline`` differences of ``column`` on the seeds both have.

    Runs with the same seed share their collected settings and initial draws, so the paired
    difference has less noise than the difference of two means. Returns one row per shared
    seed (``method``, ``baseline``, ``difference``), empty when no seed is shared.
    """
    cols = ["seed", method, baseline, "difference"]
    if df.empty or column not in df:
        return pd.DataFrame(columns=cols)
    sub = df[df["env"] == env].pivot_table(index="seed", columns="method", values=column)
    if method not in sub or baseline not in sub:
        return pd.DataFrame(columns=cols)
    out = sub[[method, baseline]].dropna()
    out["difference"] = out[method] - out[baseline]
    return out.reset_index()[cols]


def t_interval(
    values: np.ndarray | list[float] | pd.Series, level: float = 0.95
) -> tuple[float, float]:
    """Student-t interval ``(low, high)`` of the mean of ``values``: ``mean ± t * s / sqrt(n)``.

    ``s`` is the sample standard deviation (ddof=1) and ``t`` the ``(1 + level) / 2`` quantile
    of Student's t with ``n - 1`` degrees of freedom. For differences that are roughly normal it
    covers the true mean ``level`` of the time even at 3 seeds, where the percentile bootstrap
    (:func:`bootstrap_ci`) does not (:func:`null_exclusion_rate` measures both). ``(nan, nan)``
    for fewer than 2 values; ``(mean, mean)`` when all values are equal.
    """
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return (np.nan, np.nan)
    half = float(stats.t.ppf((1 + level) / 2, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    mean = float(x.mean())
    return (mean - half, mean + half)


def null_exclusion_rate(
    interval: Callable[[np.ndarray], tuple[float, float]],
    n: int,
    trials: int = 2_000,
    seed: int = 0,
) -> float:
    """How often ``interval`` excludes 0 when there is no difference at all.

    Draws ``trials`` sets of ``n`` independent standard-normal "per-seed differences" (two
    methods that are the same, up to noise) from a generator seeded with ``seed`` and returns
    the fraction whose interval lies wholly above or below 0: the rate of false verdicts. A
    95% interval should give about 0.05.
    """
    rng = np.random.default_rng(seed)
    false = 0
    for sample in rng.standard_normal((trials, n)):
        low, high = interval(sample)
        false += bool(low > 0 or high < 0)
    return false / trials


def bootstrap_ci(
    values: np.ndarray | list[float] | pd.Series,
    n_resamples: int = 10_000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval ``(low, high)`` of the mean of ``values``.

    Draws ``n_resamples`` resamples of ``values`` with replacement from a generator seeded with
    ``seed`` (so the same input always gives the same interval) and returns the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of their means. With the few seeds of
    a sweep it is too narrow: at 3 seeds it is the range of the values, and it excludes 0 for
    about a quarter of comparisons between two identical methods (:func:`null_exclusion_rate`);
    :func:`t_interval` is the one the verdicts use. ``(nan, nan)`` for no values.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return (np.nan, np.nan)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_resamples, x.size))].mean(axis=1)
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return (float(low), float(high))


def load_losses(folder: str | Path) -> pd.DataFrame:
    """Every run's loss log (``losses.csv``): one row per run and epoch, with the run's ``env``,
    ``method`` and ``seed`` beside the log's columns (``iteration``, ``epoch``, ``steps`` and
    the loss terms of ``ria_core.method.objective.LOSS_TERMS``; a term a run did not log is NaN).
    Only complete runs (with a ``metrics.json``) are read: a running one is still writing."""
    frames = []
    for path in sorted(Path(folder).glob(f"{RUN_GLOB}/{LOSSES}")):
        if not (path.parent / METRICS).exists():
            continue
        log = pd.read_csv(path)
        env, method, seed = run_key(path.parent)
        frames.append(log.assign(env=env, method=method, seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def t_p_value(values: np.ndarray | list[float] | pd.Series) -> float:
    """Two-sided p-value of Student's one-sample t-test that the mean of ``values`` is 0 (the
    test dual to :func:`t_interval`: the ``level`` interval excludes 0 exactly when the p-value
    is below ``1 - level``). NaN below 2 values; 0 or 1 when all values are equal."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return np.nan
    s = x.std(ddof=1)
    if s == 0:
        return 0.0 if x.mean() != 0 else 1.0
    t = x.mean() / (s / np.sqrt(x.size))
    return float(2 * stats.t.sf(abs(t), x.size - 1))


def holm_levels(p_values: list[float] | np.ndarray, alpha: float = 0.05) -> np.ndarray:
    """The confidence level of each comparison's interval under Holm's step-down correction.

    Sort the ``m`` p-values; the ``i``-th smallest (0-based) is tested at ``alpha / (m - i)``
    as long as every smaller one was rejected; from the first that is not, every later one
    keeps that step's level. Reading each comparison's t interval at its level then gives
    Holm's verdicts (an interval excludes 0 exactly when Holm rejects): the family-wise rate
    of false verdicts stays at most ``alpha`` however many comparisons are read. NaN
    p-values (too few seeds) take no part and get level NaN.
    """
    p = np.asarray(p_values, dtype=float)
    levels = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    m = len(valid)
    order = valid[np.argsort(p[valid], kind="stable")]
    step_alpha, stopped = alpha / max(m, 1), False
    for i, idx in enumerate(order):
        if not stopped:
            step_alpha = alpha / (m - i)
            stopped = p[idx] > step_alpha
        levels[idx] = 1 - step_alpha
    return levels


def holm_adjusted(p_values: list[float] | np.ndarray) -> np.ndarray:
    """Holm-adjusted p-values: ``max over j <= i of min(1, (m - j) * p_(j))`` for the
    ``i``-th smallest (0-based); a comparison is a verdict at family-wise level ``alpha`` when
    its adjusted p-value is at most ``alpha``. NaN stays NaN."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    m = len(valid)
    order = valid[np.argsort(p[valid], kind="stable")]
    running = 0.0
    for i, idx in enumerate(order):
        running = max(running, min(1.0, (m - i) * p[idx]))
        out[idx] = running
    return out


ESTIMATE_POINTS = 3
"""A run's value of a learning-curve measure is the mean over its last this many curve points
(on a 10-point curve of 3,000 steps: 2,400, 2,700 and 3,000 steps): fixed before the study's
runs, so no verdict depends on which single step it is read at."""

CURVE_MEASURES = (
    "knn_train",
    "knn_test",
    "knn_both",
    "ari_train",
    "ari_test",
    "ari_both",
    "pred_error_train",
    "pred_error_test",
    "pred_error_norm_train",
    "pred_error_norm_test",
)
"""The learning-curve columns that :func:`load_estimates` reads."""


def load_estimates(
    folder: str | Path, read_at: str | int = "estimate", points: int = ESTIMATE_POINTS
) -> pd.DataFrame:
    """One row per run with a learning curve: ``env``, ``method``, ``seed``, ``steps`` (the
    step read, or the first of the points averaged) and each of :data:`CURVE_MEASURES`.

    ``read_at``: ``"estimate"`` (the mean over the last ``points`` curve points, the study's
    estimator), ``"final"`` (the last point alone, which equals the run's ``analysis.json``
    and ``metrics.json``) or a number of gradient steps (the curve point at that step; runs
    without one are left out). Also ``converged_<measure>``: whether the measure moved by
    less than :data:`CONVERGED_CHANGE` (relative) over the last 20% of the run's steps
    (:func:`converged`).
    """
    curves = load_curves(folder)
    if curves.empty:
        return pd.DataFrame()
    rows = []
    for (env, method, seed), run in curves.groupby(["env", "method", "seed"], sort=True):
        run = run.sort_values("steps")
        if read_at == "estimate":
            part = run.tail(points)
        elif read_at == "final":
            part = run.tail(1)
        else:
            part = run[run["steps"] == float(read_at)]
            if part.empty:
                continue
        row = {"env": env, "method": method, "seed": int(seed), "steps": float(part["steps"].min())}
        for column in CURVE_MEASURES:
            row[column] = float(part[column].mean()) if column in part else np.nan
            row[f"converged_{column}"] = (
                converged(run["steps"].to_numpy(), run[column].to_numpy())
                if column in run
                else None
            )
        rows.append(row)
    return pd.DataFrame(rows)


CONVERGED_CHANGE = 0.05
"""The convergence criterion: a measure has converged when its value at the end of the run
differs from its value at 80% of the run's steps by less than this fraction of the end value."""


def converged(
    steps: np.ndarray, values: np.ndarray, change: float = CONVERGED_CHANGE
) -> bool | None:
    """Whether ``values`` (a learning curve over ``steps``) moved by less than ``change`` of
    its final value over the last 20% of the steps; None when the curve has no value there
    (a method without contexts) or no point at or before 80% of the steps."""
    steps, values = np.asarray(steps, dtype=float), np.asarray(values, dtype=float)
    if len(values) < 2 or np.isnan(values[-1]):
        return None
    before = np.flatnonzero(steps <= 0.8 * steps[-1])
    if len(before) == 0 or np.isnan(values[before[-1]]):
        return None
    end, start = values[-1], values[before[-1]]
    return bool(abs(end - start) < change * abs(end))


def load_setting_errors(folder: str | Path) -> pd.DataFrame:
    """One row per run, split and setting of the ``balanced`` measurement's prediction
    errors: ``env``, ``method``, ``seed``, ``split``, ``setting`` (index into the split's
    list), ``raw`` and ``normalised`` (the mean one-step error of that setting's held-out
    transitions). Empty when no run has them."""
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_metrics(metrics_path.parent)
        for split, detail in (m.get("prediction_error_detail") or {}).items():
            raw, norm = detail["raw"]["per_setting"], detail["normalised"]["per_setting"]
            for setting in raw:
                rows.append(
                    {
                        "env": m["env"],
                        "method": m["method"],
                        "seed": m["seed"],
                        "split": split,
                        "setting": int(setting),
                        "raw": raw[setting],
                        "normalised": norm[setting],
                    }
                )
    return pd.DataFrame(rows)


def load_return_curves(folder: str | Path) -> pd.DataFrame:
    """One row per run and iteration of the runs that recorded a return curve
    (``Config.return_curve``): ``env``, ``method``, ``seed``, ``iteration``, ``transitions``
    (data collected by then), ``test_return`` and ``test_return_std`` (over the run's test
    episodes). Empty when no run has one."""
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_metrics(metrics_path.parent)
        for point in m.get("return_curve") or []:
            rows.append({"env": m["env"], "method": m["method"], "seed": m["seed"], **point})
    return pd.DataFrame(rows)


def load_setting_returns(folder: str | Path) -> pd.DataFrame:
    """One row per run and evaluated test setting: ``env``, ``method``, ``seed``, ``setting``
    (index into the family's test settings) and ``test_return`` (the mean over that setting's
    episodes). Empty when no run evaluated returns."""
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_metrics(metrics_path.parent)
        for setting, value in ((m.get("test_return") or {}).get("per_setting") or {}).items():
            rows.append(
                {
                    "env": m["env"],
                    "method": m["method"],
                    "seed": m["seed"],
                    "setting": int(setting),
                    "test_return": value,
                }
            )
    return pd.DataFrame(rows)
