"""Re-run stored runs at the current code and say, figure by figure, whether they reproduce:
``ria verify DIR --sample N``.

A stored run is reproducible when rerunning its ``config.json`` gives its ``metrics.json``
and ``analysis.json`` again. On one kind of CPU, with the thread count the config stores,
every number should come back bit for bit; on another CPU (or with another thread count,
which reorders float sums the same way) they drift, and how far is worth knowing before a
verdict is read from a few seeds. ``--threads`` reruns with another thread count to measure
that drift.
"""

from __future__ import annotations

import datetime
import math
import platform
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ria_core.experiment.run_folder import ANALYSIS, CONFIG, METRICS, RUN_GLOB, read_config
from ria_core.files import read_json

NOT_COMPARED = ("wall_time", "code_version", "config", "provenance.commit", "provenance.clean")
"""Leaves of ``metrics.json`` that say how and where a run ran, not what it found."""

HEADLINE = (
    f"{METRICS}:prediction_error.test",
    f"{METRICS}:prediction_error.train",
    f"{ANALYSIS}:measures.train.knn_accuracy",
    f"{ANALYSIS}:measures.test.knn_accuracy",
    f"{ANALYSIS}:clustering.train.ari",
    f"{ANALYSIS}:clustering.test.ari",
    f"{ANALYSIS}:clustering.both.ari",
    f"{ANALYSIS}:w_auroc",
)
"""The figures printed for every verified run (all others are counted)."""


def stored_runs(folder: str | Path) -> list[Path]:
    """The complete run folders (with ``config.json`` and ``metrics.json``) of a folder of
    runs, sorted."""
    return sorted(
        p.parent for p in Path(folder).glob(f"{RUN_GLOB}/{METRICS}") if (p.parent / CONFIG).exists()
    )


def sample_runs(folder: str | Path, n: int, seed: int = 0) -> list[Path]:
    """``n`` of :func:`stored_runs`, drawn without replacement from a generator seeded with
    ``seed`` (all of them when there are at most ``n``), in sorted order."""
    runs = stored_runs(folder)
    if not runs:
        raise ValueError(f"no complete run in {folder}: expected ENV/METHOD/seedN/metrics.json")
    if n < 1:
        raise ValueError(f"sample must be >= 1, got {n}")
    if n >= len(runs):
        return runs
    picks = np.random.default_rng(seed).choice(len(runs), size=n, replace=False)
    return [runs[i] for i in sorted(picks)]


def _leaves(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def figures(run_dir: Path) -> dict[str, Any]:
    """Every number and string a run found: the leaves of its ``metrics.json`` (less
    :data:`NOT_COMPARED`) and ``analysis.json``, keyed ``FILE:path.to.leaf``."""
    out = {}
    for name in (METRICS, ANALYSIS):
        path = Path(run_dir) / name
        if not path.exists():
            continue
        for key, value in _leaves(read_json(path)):
            if name == METRICS and any(
                key == skip or key.startswith(skip + ".") or key.startswith(skip + "[")
                for skip in NOT_COMPARED
            ):
                continue
            out[f"{name}:{key}"] = value
    return out


def compare(stored: dict[str, Any], rerun: dict[str, Any], rtol: float = 0.0) -> pd.DataFrame:
    """One row per figure of ``stored``: ``figure``, ``stored``, ``rerun``, ``rel_diff`` (for
    numbers: ``|rerun - stored| / max(|stored|, 1e-12)``) and ``same`` (equal, or for numbers
    within ``rtol``; NaN equals NaN). A figure missing from ``rerun`` is not the same."""
    rows = []
    for key, old in stored.items():
        new = rerun.get(key, "(missing)")
        rel = np.nan
        if _is_number(old) and _is_number(new):
            if math.isnan(old) and math.isnan(new):
                same, rel = True, 0.0
            else:
                rel = abs(new - old) / max(abs(old), 1e-12)
                same = rel <= rtol
        else:
            same = old == new
        rows.append({"figure": key, "stored": old, "rerun": new, "rel_diff": rel, "same": same})
    return pd.DataFrame(rows, columns=["figure", "stored", "rerun", "rel_diff", "same"])


def processor() -> str:
    """The CPU's model name (``lscpu``'s, from ``/proc/cpuinfo`` on Linux), else what
    ``platform.processor()`` says: float results are bit-identical only on one kind."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine() or "unknown"


def record(table: pd.DataFrame, threads: int | None, rtol: float) -> dict[str, Any]:
    """What a :func:`verify` found, as a JSON-able record (``ria verify --record FILE``): for
    each rerun run the figures compared, how many came back, the largest relative difference
    and the :data:`HEADLINE` figures stored and rerun; and the code, processor and threads of
    the rerun, so that a book can quote it and say where it was measured."""
    from ria_core.experiment.runs import code_version

    runs = []
    for name, sub in table.groupby("run", sort=True):
        head = sub[sub["figure"].isin(HEADLINE)]
        runs.append(
            {
                "run": name,
                "figures": len(sub),
                "same": int(sub["same"].sum()),
                "largest_rel_diff": float(np.nan_to_num(sub["rel_diff"].max())),
                "headline": {
                    r["figure"]: {"stored": r["stored"], "rerun": r["rerun"]}
                    for _, r in head.iterrows()
                },
            }
        )
    return {
        "code_version": code_version(),
        "processor": processor(),
        "threads": threads,
        "rtol": rtol,
        "date": datetime.date.today().isoformat(),
        "runs": runs,
    }


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def rerun(run_dir: Path, out_dir: Path, threads: int | None = None) -> Path:
    """Run ``run_dir``'s ``config.json`` again into ``out_dir`` (with its analysis when the
    stored run has one), at the current code; ``threads`` replaces the stored thread count."""
    from ria_core.experiment.runs import run

    config = read_config(Path(run_dir) / CONFIG)
    if threads is not None:
        config = config.replace(threads=threads)
    run(config, out_dir, force=True, progress=False, analyse=(Path(run_dir) / ANALYSIS).exists())
    return out_dir


def verify(
    folder: str | Path,
    sample: int,
    seed: int = 0,
    threads: int | None = None,
    rtol: float = 0.0,
    work_dir: str | Path | None = None,
) -> tuple[pd.DataFrame, str]:
    """Re-run ``sample`` stored runs of ``folder`` and compare their figures.

    Returns the table of every compared figure (:func:`compare`, with a ``run`` column) and
    the text ``ria verify`` prints: per run, the :data:`HEADLINE` figures stored and rerun, and
    how many of all its figures are the same. Reruns go into ``work_dir`` (default: a
    temporary folder, removed afterwards).
    """
    runs = sample_runs(folder, sample, seed)
    tables, lines = [], []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(work_dir) if work_dir is not None else Path(tmp)
        for run_dir in runs:
            name = "/".join(run_dir.parts[-3:])
            new_dir = rerun(run_dir, base / name.replace("/", "-"), threads)
            table = compare(figures(run_dir), figures(new_dir), rtol).assign(run=name)
            tables.append(table)
            same = int(table["same"].sum())
            worst = table["rel_diff"].max()
            lines.append(
                f"{name}: {same} of {len(table)} figures reproduced"
                + ("" if same == len(table) else f" (largest relative difference {worst:.3g})")
            )
            head = table[table["figure"].isin(HEADLINE)]
            for _, r in head.iterrows():
                mark = "same" if r["same"] else f"differs by {r['rel_diff']:.2%}"
                lines.append(f"  {r['figure']:<45} {r['stored']:<12.6g} {r['rerun']:<12.6g} {mark}")
    everything = pd.concat(tables, ignore_index=True)
    how = f"threads={threads}" if threads is not None else "the stored thread count"
    tol = "bit for bit" if rtol == 0 else f"to a relative {rtol:g}"
    lines.append(
        f"{int(everything['same'].sum())} of {len(everything)} figures of {len(runs)} runs "
        f"reproduced {tol}, rerun with {how}."
    )
    return everything, "\n".join(lines)
