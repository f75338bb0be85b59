"""Do the study's verdicts survive a second look? ``ria report DIR --robustness``.

A verdict read from a handful of seeds should not change when the same runs are read in
another, equally fair way. :func:`verdict_robustness` reads the paired comparisons of a
``balanced`` study (:data:`ria_core.experiment.report.MEASURED`, Holm-corrected) in several ways:

* ``estimate``: the study's estimator, the mean over each run's last curve points;
* ``final``: the last curve point alone (the run's ``analysis.json``);
* ``neighbour``: the curve point before the last (one curve interval earlier);
* ``refit``: the final step with K-means refitted on the stored contexts from other random
  starts (the ARIs only; the kNN accuracy and the errors involve no random start);
* ``rerun``: the estimator with the runs of a second folder, made with other float rounding
  (a sweep of some of the same configs with another thread count), in place of their
  originals, when one is given.

A comparison whose verdict differs between readings is *fragile*: the book names it so.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ria_core.analysis.clustering import kmeans_solutions
from ria_core.analysis.contexts import load_contexts
from ria_core.experiment.report import MEASURED, measured_comparisons
from ria_core.experiment.results import load_curves, load_estimates, load_results
from ria_core.experiment.run_folder import CONTEXTS, ROBUSTNESS, run_dir_for
from ria_core.files import read_json, write_json_atomic

REFIT_SEED = 1_000
"""First K-means random state of the refit reading (the runs' own analysis starts at 0)."""


def refit_estimates(folder: str | Path, restarts: int = 50, seed: int = REFIT_SEED) -> pd.DataFrame:
    """:func:`ria_core.experiment.results.load_estimates` at ``read_at="final"``, with ``ari_train``
    and ``ari_test`` recomputed from each run's ``contexts.npz`` by K-means from other starts."""
    final = load_estimates(folder, read_at="final")
    for i, row in final.iterrows():
        path = run_dir_for(Path(folder), row["env"], row["method"], int(row["seed"]))
        path = path / CONTEXTS
        if not path.exists():
            continue
        contexts = load_contexts(path)
        for split, mask in (("train", ~contexts.is_test), ("test", contexts.is_test)):
            if len(np.unique(contexts.labels[mask])) < 2:
                continue
            scores = kmeans_solutions(
                contexts.Z[mask], contexts.labels[mask], restarts=restarts, seed=seed
            )
            final.at[i, f"ari_{split}"] = scores["ari"]
    return final


def with_reruns(estimates: pd.DataFrame, reruns: pd.DataFrame) -> pd.DataFrame:
    """``estimates`` with the rows of the runs in ``reruns`` (same env, method and seed)
    replaced by theirs: the study as it would read had those runs been made with other float
    rounding."""
    if reruns.empty:
        return estimates
    key = ["env", "method", "seed"]
    kept = estimates.merge(reruns[key], on=key, how="left", indicator=True)
    kept = kept[kept["_merge"] == "left_only"].drop(columns="_merge")
    return pd.concat([kept, reruns], ignore_index=True)


def rerun_drift(folder: str | Path, rerun_folder: str | Path) -> pd.DataFrame:
    """How far the runs of ``rerun_folder`` (the same configs made with other float rounding)
    moved from their originals in ``folder``: one row per run found in both and measure of
    :data:`ria_core.experiment.report.MEASURED`, with ``env``, ``method``, ``seed``, ``metric``, the
    ``original`` and ``rerun`` estimates and ``drift`` (rerun - original)."""
    key = ["env", "method", "seed"]
    original, rerun = load_estimates(folder), load_estimates(rerun_folder)
    columns = [*key, "metric", "original", "rerun", "drift"]
    if original.empty or rerun.empty:
        return pd.DataFrame(columns=columns)
    both = original.merge(rerun, on=key, suffixes=("_original", "_rerun"))
    rows = [
        {
            **{k: r[k] for k in key},
            "metric": metric,
            "original": r[f"{column}_original"],
            "rerun": r[f"{column}_rerun"],
            "drift": r[f"{column}_rerun"] - r[f"{column}_original"],
        }
        for _, r in both.iterrows()
        for metric, (column, _) in MEASURED.items()
    ]
    return pd.DataFrame(rows, columns=columns)


def neighbour_step(folder: str | Path) -> float | None:
    """The curve step just before the last one shared by the folder's runs (None without)."""
    curves = load_curves(folder)
    if curves.empty:
        return None
    steps = sorted(curves["steps"].unique())
    return float(steps[-2]) if len(steps) >= 2 else None


def verdict_robustness(
    folder: str | Path, env: str, rerun_folder: str | Path | None = None
) -> pd.DataFrame:
    """One row per paired comparison of ``env`` the paper ranks: ``method``, ``baseline``,
    ``metric``, the verdict under each reading (module docstring) and ``fragile`` (the
    verdicts differ). Verdicts are Holm-corrected within each reading."""
    df = load_results(folder)
    readings = {
        "estimate": load_estimates(folder),
        "final": load_estimates(folder, read_at="final"),
    }
    step = neighbour_step(folder)
    if step is not None:
        readings["neighbour"] = load_estimates(folder, read_at=step)
    readings["refit"] = refit_estimates(folder)
    if rerun_folder is not None:
        readings["rerun"] = with_reruns(readings["estimate"], load_estimates(rerun_folder))
    table = None
    for name, estimates in readings.items():
        if estimates.empty or env not in set(estimates["env"]):
            continue
        comp = measured_comparisons(estimates, df, env)
        comp = comp[comp["paper_ranks"]][["method", "baseline", "metric", "verdict"]]
        comp = comp.rename(columns={"verdict": name})
        table = comp if table is None else table.merge(comp, how="outer")
    if table is None:
        return pd.DataFrame(columns=["method", "baseline", "metric", "fragile"])
    names = [c for c in table.columns if c in readings]
    table["fragile"] = table[names].nunique(axis=1, dropna=False) > 1
    return table.reset_index(drop=True)


def _runs_read(folder: str | Path, env: str) -> list[list]:
    """The ``[method, seed]`` pairs of ``env``'s runs in ``folder``, sorted."""
    runs = load_results(folder)
    runs = runs[runs["env"] == env].sort_values(["method", "seed"])
    return [[m, int(s)] for m, s in zip(runs["method"], runs["seed"], strict=True)]


def write_robustness(
    folder: str | Path, env: str, rerun_folder: str | Path | None = None
) -> tuple[pd.DataFrame, Path]:
    """:func:`verdict_robustness`, stored in ``FOLDER/ENV/robustness.json`` with the runs it
    read (``[method, seed]`` pairs) and the rerun folder's name, so that a reader of the file
    (the research record, ``notebooks/r2_study_results``) can tell whether it still describes
    the folder's runs."""
    table = verdict_robustness(folder, env, rerun_folder=rerun_folder)
    record = {
        "env": env,
        "runs": _runs_read(folder, env),
        "rerun_folder": None if rerun_folder is None else Path(rerun_folder).name,
        "table": json.loads(table.to_json(orient="records")),
    }
    path = Path(folder) / env / ROBUSTNESS
    write_json_atomic(path, record)
    return table, path


def load_robustness(folder: str | Path, env: str) -> pd.DataFrame:
    """The table :func:`write_robustness` stored for ``env``, after checking that it was made
    from the runs the folder holds now (else ValueError, naming the command that remakes it)."""
    path = Path(folder) / env / ROBUSTNESS
    if not path.exists():
        raise FileNotFoundError(f"no {path}: run `ria report {folder} --robustness`")
    record = read_json(path)
    now = _runs_read(folder, env)
    if record["runs"] != now:
        gone = len([r for r in record["runs"] if r not in now])
        new = len([r for r in now if r not in record["runs"]])
        raise ValueError(
            f"{path} describes other runs than {folder} holds ({new} new, {gone} gone): run "
            f"`ria report {folder} --robustness` again"
        )
    table = pd.DataFrame(record["table"])
    table.attrs["rerun_folder"] = record["rerun_folder"]
    return table
