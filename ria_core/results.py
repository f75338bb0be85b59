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
from ria_core.files import read_json
from ria_core.run_folder import ANALYSIS, LOSSES, METRICS, RUN_GLOB, run_key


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
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_json(metrics_path)
        ret = m["test_return"] or {"mean": np.nan, "std": np.nan}
        row = {
            "env": m["env"],
            "method": m["method"],
            "seed": m["seed"],
            "scale": m["scale"],
            "test_return": ret["mean"],
            "test_return_std": ret["std"],
            "pred_error_test": m["prediction_error"]["test"],
            "pred_error_train": m["prediction_error"]["train"],
            "train_seconds": m.get("wall_time", {}).get("train", np.nan),
            "code_version": m.get("code_version"),
        }
        analysis = metrics_path.parent / ANALYSIS
        if analysis.exists():
            a = read_json(analysis)
            for k, v in a["clustering"]["both"].items():
                row[f"cluster_{k}"] = v
            # AUROCs of the similarity w and of the relational head for same- vs
            # different-environment pairs (None in analysis.json when there is no head).
            row["w_auroc"] = a.get("w_auroc", np.nan)
            row["head_auroc"] = np.nan if a.get("head_auroc") is None else a["head_auroc"]
            for split in ("train", "test"):
                for k, v in a["clustering"].get(split, {}).items():
                    row[f"cluster_{split}_{k}"] = v
        rows.append(row)
    return pd.DataFrame(rows)


def load_curves(folder: str | Path) -> pd.DataFrame:
    """One row per learning-curve point of every run: ``env``, ``method``, ``seed``, then the
    curve's columns (``steps``, ``ari_train``, ``ari_test``, ``ari_both``, ``pred_error_train``,
    ``pred_error_test``; see ``ria_core.curve``).

    Runs without a curve (written before curves were recorded, or with ``curve_points=0``)
    contribute no rows; empty DataFrame when no run has one.
    """
    rows = []
    for metrics_path in _metrics_files(folder):
        m = read_json(metrics_path)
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
    the loss terms of ``ria_core.objective.LOSS_TERMS``; a term a run did not log is NaN).
    Only complete runs (with a ``metrics.json``) are read: a running one is still writing."""
    frames = []
    for path in sorted(Path(folder).glob(f"{RUN_GLOB}/{LOSSES}")):
        if not (path.parent / METRICS).exists():
            continue
        log = pd.read_csv(path)
        env, method, seed = run_key(path.parent)
        frames.append(log.assign(env=env, method=method, seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
