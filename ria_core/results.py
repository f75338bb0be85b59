"""Read a folder of run results (``ria sweep`` output) into tables beside the paper's numbers.

The folder holds ``ENV/METHOD/seedN/`` run folders; each contributes its ``metrics.json`` and,
when ``ria analyse`` ran on it, its ``analysis.json``. Results folders are committed without the
checkpoints (``model.pt``, ``data.npz``), which ``git`` ignores there.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ria_core import paper


def load_results(folder: str | Path) -> pd.DataFrame:
    """One row per run: env, method, seed, scale, test return, prediction errors, clustering."""
    rows = []
    for metrics_path in sorted(Path(folder).glob("*/*/seed*/metrics.json")):
        m = json.loads(metrics_path.read_text())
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
            "train_seconds": m["wall_time"]["train"],
            "code_version": m["code_version"],
        }
        analysis = metrics_path.parent / "analysis.json"
        if analysis.exists():
            a = json.loads(analysis.read_text())
            for k, v in a["clustering"]["both"].items():
                row[f"cluster_{k}"] = v
            for split in ("train", "test"):
                for k, v in a["clustering"].get(split, {}).items():
                    row[f"cluster_{split}_{k}"] = v
        rows.append(row)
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
