"""The run-folder format: what a run folder holds, how it is written and read, and where the
runs of a sweep lie.

A run folder holds

* ``config.json``: the :class:`~ria_core.method.config.Config`;
* ``losses.csv``: one row per epoch, the columns :data:`LOSS_COLUMNS`;
* ``curve.csv``: the learning curve (``ria_core.experiment.curve.CURVE_COLUMNS``), when one is
  recorded;
* ``model.pt``: the weights and constructor arguments, after every iteration;
* ``data.npz``: every trajectory collected;
* ``iterations.json``: the rows of the iterations done so far, rewritten after each one, so
  that a run stopped half-way keeps them (its return curve, say);
* ``train.json``: the wall time and one row per iteration, when training ends;
* ``analysis.json``: the scores of the contexts (``ria analyse``,
  :func:`ria_core.experiment.runs.analyse_run`), written after its other files
  (:data:`ANALYSIS_FILES`): ``contexts.npz`` and the figures;
* ``metrics.json``: the evaluation (``ria run``), written last: it marks a run complete.

:func:`ria_core.experiment.training.train` writes the first seven through a :class:`RunWriter`; what
"complete" and "whole" mean is in :mod:`ria_core.experiment.runs`. Every file is written whole to a
temporary name and then moved into place (:mod:`ria_core.files`), so no reader ever sees part
of one. A folder of runs (``ria sweep``'s output) holds one run folder per
``ENV/METHOD/seedN`` (:func:`run_dir_for`), and beside them the figures and files of
``ria report`` in each family's folder (:data:`CURVES_FIGURE`, :data:`RETURNS_FIGURE`,
:data:`ROBUSTNESS`).

Every file name is spelled here and only here; the readers below (:func:`read_config`,
:func:`read_iterations`, :func:`read_metrics`, :func:`metrics_row`) are how the rest of the
library and the notebooks open a run folder.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ria_core.envs import get_family
from ria_core.experiment.curve import CURVE_COLUMNS
from ria_core.files import (
    DamagedRunError,
    atomic_write,
    read_json,
    read_table,
    write_json_atomic,
)
from ria_core.method.config import Config
from ria_core.method.data import TransitionDataset
from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.factory import load_model, resolve_device
from ria_core.method.objective import LOSS_TERMS

CONFIG = "config.json"
LOSSES = "losses.csv"
CURVE = "curve.csv"
MODEL = "model.pt"
DATA = "data.npz"
ITERATIONS = "iterations.json"
TRAIN = "train.json"
ANALYSIS = "analysis.json"
METRICS = "metrics.json"
CONTEXTS = "contexts.npz"
PCA_FIGURE = "pca.png"
TSNE_FIGURE = "tsne.png"
SIMILARITY_FIGURE = "similarity.png"
PAIR_SCORES_FIGURE = "pair_scores.png"

ANALYSIS_FILES = (
    ANALYSIS,
    CONTEXTS,
    PCA_FIGURE,
    TSNE_FIGURE,
    SIMILARITY_FIGURE,
    PAIR_SCORES_FIGURE,
)
"""Everything ``ria analyse`` writes into a run folder
(:func:`ria_core.experiment.runs.analyse_run`)."""

CURVES_FIGURE = "curves.png"
"""``ria report``'s learning curves, one per family folder of a folder of runs."""
RETURNS_FIGURE = "returns.png"
"""``ria report``'s return curves, one per family folder of a folder of runs."""
ROBUSTNESS = "robustness.json"
"""``ria report --robustness``'s checks (:func:`ria_core.experiment.robustness.write_robustness`),
one per family folder of a folder of runs: ``FOLDER/ENV/robustness.json``."""

LOSS_COLUMNS = ("iteration", "epoch", "steps", *LOSS_TERMS)
"""Columns of ``losses.csv``: the epoch's place, then the mean of each loss term
(:data:`ria_core.method.objective.LOSS_TERMS`) over its steps."""

JSON_KEYS: dict[str, tuple[str, ...]] = {
    TRAIN: ("wall_time", "iterations"),
    METRICS: ("env", "method", "seed", "scale", "test_return", "prediction_error"),
    ANALYSIS: ("clustering",),
}
"""Keys that every whole JSON file of a run folder holds (what the readers of results rely on)."""

RUN_GLOB = "*/*/seed*"
"""The run folders of a folder of runs, as a ``Path.glob`` pattern."""


# ---------------------------------------------------------------------- where runs lie
def run_dir_for(out: Path, env: str, method: str, seed: int) -> Path:
    """Where a folder of runs ``out`` keeps the run of (env, method, seed)."""
    return Path(out) / env / method / f"seed{seed}"


def run_key(run_dir: Path) -> tuple[str, str, int]:
    """``(env, method, seed)`` of a run folder laid out by :func:`run_dir_for`."""
    run_dir = Path(run_dir)
    seed = run_dir.name
    if not seed.startswith("seed") or not seed[len("seed") :].isdigit():
        raise ValueError(f"{run_dir} is not an ENV/METHOD/seedN run folder")
    return run_dir.parent.parent.name, run_dir.parent.name, int(seed[len("seed") :])


# ---------------------------------------------------------------------- what a run loads into
@dataclass
class TrainResult:
    """What :func:`ria_core.experiment.training.train` returns, and :func:`load_run` reads back: the
    trained model and everything needed to analyse it."""

    model: ContextualDynamics
    """The trained encoder + dynamics + head, in eval mode."""
    dataset: TransitionDataset
    """All training trajectories collected."""
    config: Config
    """The configuration that produced this run."""
    run_dir: Path | None
    """The run folder (None when training ran without one)."""
    losses: list[dict[str, float]] = field(default_factory=list)
    """One row per epoch: iteration, epoch, steps and the mean of each loss term."""
    iterations: list[dict[str, float]] = field(default_factory=list)
    """One row per iteration: mean return of the episodes collected, wall times."""
    wall_time: float = 0.0
    """Seconds spent in :func:`ria_core.experiment.training.train`."""
    curve: list[dict[str, float]] = field(default_factory=list)
    """Learning-curve rows (``ria_core.experiment.curve.CURVE_COLUMNS``), when
    ``config.curve_points``."""


# ---------------------------------------------------------------------- writing
class RunWriter:
    """Writes a run folder as training goes, so a crash loses at most one iteration.

    ``losses.csv`` and ``curve.csv`` are rewritten whole after each row rather than appended
    to, so no reader ever sees half a row. With ``run_dir`` None every method does nothing.
    """

    def __init__(self, run_dir: Path | None, config: Config) -> None:
        self.run_dir = run_dir
        self._losses: list[dict[str, float]] = []
        if run_dir is None:
            return
        run_dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(run_dir / CONFIG, config.to_dict())

    def curve(self, rows: list[dict[str, float]]) -> None:
        """Write the learning curve so far."""
        if self.run_dir is not None and rows:
            write_csv(self.run_dir / CURVE, list(CURVE_COLUMNS), rows)

    def epoch(self, row: dict[str, float]) -> None:
        """Add one epoch's row (:data:`LOSS_COLUMNS`) to ``losses.csv``."""
        if self.run_dir is not None:
            self._losses.append(row)
            write_csv(self.run_dir / LOSSES, list(LOSS_COLUMNS), self._losses)

    def checkpoint(self, model: ContextualDynamics, dataset: TransitionDataset) -> None:
        """Save the model and the data so far."""
        if self.run_dir is not None:
            model.save(self.run_dir / MODEL)  # both saves are atomic
            dataset.save(self.run_dir / DATA)

    def iteration(self, rows: list[dict[str, Any]]) -> None:
        """Write the rows of the iterations done so far (``iterations.json``)."""
        if self.run_dir is not None:
            write_json_atomic(self.run_dir / ITERATIONS, rows)

    def finish(self, info: dict[str, Any]) -> None:
        """Write ``train.json`` (:data:`JSON_KEYS`)."""
        if self.run_dir is not None:
            write_json_atomic(self.run_dir / TRAIN, info)


def write_csv(path: Path, columns: list[str], rows: list[dict[str, float]]) -> None:
    """Write ``rows`` under the header ``columns`` to ``path``, atomically."""
    with atomic_write(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def write_metrics(run_dir: Path, metrics: dict[str, Any]) -> None:
    """Write a run's evaluation to ``metrics.json``, atomically. It is the file that marks a run
    complete, so its writers write it last. ValueError for a dict without the keys that its
    readers rely on (:data:`JSON_KEYS`), before anything is written."""
    _check_keys(METRICS, metrics)
    write_json_atomic(Path(run_dir) / METRICS, metrics)


def write_analysis(run_dir: Path, analysis: dict[str, Any]) -> None:
    """Write a run's context analysis to ``analysis.json``, atomically and after its figures and
    ``contexts.npz`` (:data:`ANALYSIS_FILES`), so that the file vouches for them. ValueError for a
    dict without the keys of :data:`JSON_KEYS`."""
    _check_keys(ANALYSIS, analysis)
    write_json_atomic(Path(run_dir) / ANALYSIS, analysis, default=float)


def _check_keys(name: str, record: dict[str, Any]) -> None:
    missing = [k for k in JSON_KEYS[name] if k not in record]
    if missing:
        raise ValueError(f"a {name} needs the keys {', '.join(missing)}, which this one lacks")


# ---------------------------------------------------------------------- reading
def read_config(path: str | Path) -> Config:
    """The :class:`Config` stored in a run's ``config.json`` (``path``: the file, or the run
    folder that holds it).

    :class:`ria_core.files.DamagedRunError` when the file is not whole JSON or not a config.
    """
    path = Path(path)
    if path.is_dir():
        path = path / CONFIG
    data = read_json(path)
    try:
        return Config.from_dict(data)
    except (TypeError, ValueError, AttributeError) as err:
        raise DamagedRunError(path, f"not a run config ({err})") from None


def read_iterations(run_dir: str | Path) -> list[dict[str, Any]]:
    """The rows of the iterations a run has done (``iterations.json``): per iteration its
    number, the transitions so far, the seconds of collection and training, and where a return
    curve is planned its ``test_return`` (``mean``, ``std``, ``per_setting``)."""
    path = Path(run_dir) / ITERATIONS
    rows = read_json(path)
    if not isinstance(rows, list):
        raise DamagedRunError(path, f"not an {ITERATIONS} (no JSON list)")
    return rows


def read_metrics(run_dir: str | Path) -> dict[str, Any]:
    """A complete run's evaluation (``metrics.json``; keys: :data:`JSON_KEYS`)."""
    path = Path(run_dir) / METRICS
    metrics = read_json(path)
    missing = [k for k in JSON_KEYS[METRICS] if not isinstance(metrics, dict) or k not in metrics]
    if missing:
        raise DamagedRunError(path, f"not a whole {METRICS}: no {', '.join(missing)}")
    return metrics


def metrics_row(run_dir: str | Path) -> dict[str, Any]:
    """One flat row of a complete run: env, method, seed, scale, test return, prediction
    errors, provenance, and from ``analysis.json`` (when there is one) the clustering scores.

    The columns, which :func:`ria_core.experiment.results.load_results` gathers into a table:
    ``test_return`` and ``test_return_std`` (NaN without returns); ``pred_error_test`` and
    ``pred_error_train``; ``pred_{raw,normalised}_{test,train}_{mean,median}`` for the balanced
    measurement; ``cluster_<metric>`` for the pooled train and test settings,
    ``cluster_train_<metric>`` and ``cluster_test_<metric>`` for each alone; ``w_auroc`` and
    ``head_auroc`` (NaN without a head); ``knn_accuracy_<split>``, ``silhouette_<split>``,
    ``chance_<split>``; and ``code_version``, ``commit``, ``clean``, ``data_digest``,
    ``collect``, ``measurement``.
    """
    run_dir = Path(run_dir)
    m = read_metrics(run_dir)
    ret = m["test_return"] or {"mean": float("nan"), "std": float("nan")}
    provenance = m.get("provenance", {})
    config = m.get("config", {})
    row = {
        "env": m["env"],
        "method": m["method"],
        "seed": m["seed"],
        "scale": m["scale"],
        "test_return": ret["mean"],
        "test_return_std": ret["std"],
        "pred_error_test": m["prediction_error"]["test"],
        "pred_error_train": m["prediction_error"]["train"],
        "train_seconds": m.get("wall_time", {}).get("train", float("nan")),
        "code_version": m.get("code_version"),
        "commit": provenance.get("commit"),
        "clean": provenance.get("clean"),
        "data_digest": provenance.get("data_digest"),
        "collect": config.get("collect"),
        "measurement": config.get("measurement", "legacy"),
    }
    for split, detail in (m.get("prediction_error_detail") or {}).items():
        for space in ("raw", "normalised"):
            row[f"pred_{space}_{split}_mean"] = detail[space]["mean"]
            row[f"pred_{space}_{split}_median"] = detail[space]["median"]
    if (run_dir / ANALYSIS).exists():
        a = read_json(run_dir / ANALYSIS)
        for k, v in a["clustering"]["both"].items():
            row[f"cluster_{k}"] = v
        # AUROCs of the similarity w and of the relational head for same- vs
        # different-environment pairs (None in analysis.json when there is no head).
        row["w_auroc"] = a.get("w_auroc", float("nan"))
        row["head_auroc"] = float("nan") if a.get("head_auroc") is None else a["head_auroc"]
        for split in ("train", "test"):
            for k, v in a["clustering"].get(split, {}).items():
                row[f"cluster_{split}_{k}"] = v
        for split, measures in (a.get("measures") or {}).items():
            for k in ("knn_accuracy", "silhouette", "chance"):
                row[f"{k}_{split}"] = measures[k]
    return row


def load_run(run_dir: str | Path, device: str | None = None) -> TrainResult:
    """Reload a run folder written by :func:`ria_core.experiment.training.train` (model, data,
    config, loss log), with the model on ``device`` (``cpu`` | ``cuda`` | ``auto``; default: the
    device of the run's config, so a reloaded run evaluates where it was trained).

    Runs no code from the folder's files. A missing file raises :class:`FileNotFoundError`, a
    truncated or corrupted one :class:`ria_core.files.DamagedRunError`; both say which file.
    """
    run_dir = Path(run_dir)
    missing = [n for n in (CONFIG, MODEL, DATA) if not (run_dir / n).exists()]
    if missing:
        raise FileNotFoundError(f"{run_dir} is not a complete run folder: missing {missing}")
    config = read_config(run_dir / CONFIG)
    model = load_model(run_dir / MODEL, resolve_device(config.device if device is None else device))
    model.eval()
    if model.method.name != config.method:
        raise ValueError(
            f"{run_dir}: {MODEL} holds a '{model.method.name}' model but {CONFIG} says "
            f"'{config.method}'"
        )
    spec = get_family(config.env)
    if (model.obs_dim, model.act_dim) != (spec.obs_dim, spec.act_dim):
        raise ValueError(
            f"{run_dir}: {MODEL} was trained on another family (obs {model.obs_dim}, act "
            f"{model.act_dim}) but {CONFIG} says '{config.env}' (obs {spec.obs_dim}, act "
            f"{spec.act_dim})"
        )
    dataset = TransitionDataset.load(run_dir / DATA)
    info = read_json(run_dir / TRAIN) if (run_dir / TRAIN).exists() else {}
    if not isinstance(info, dict):
        raise DamagedRunError(run_dir / TRAIN, f"not a {TRAIN} (no JSON object)")
    return TrainResult(
        model=model,
        dataset=dataset,
        config=config,
        run_dir=run_dir,
        losses=read_table(run_dir / LOSSES),
        iterations=info.get("iterations", []),
        wall_time=info.get("wall_time", 0.0),
        curve=read_table(run_dir / CURVE),
    )


def check_run_files(run_dir: Path, skip: tuple[str, ...] = ()) -> None:
    """Raise :class:`DamagedRunError` for the first file of ``run_dir`` that is there but not
    whole; files that are absent, or named in ``skip``, are not checked (a missing one is for
    the caller to judge).

    Loads the checkpoint and the data in full: a fraction of a second at the smoke and book
    scales, small beside a run's time at any.
    """
    run_dir = Path(run_dir)
    if (run_dir / CONFIG).exists():
        read_config(run_dir / CONFIG)
    for name, keys in JSON_KEYS.items():
        path = run_dir / name
        if name in skip or not path.exists():
            continue
        data = read_json(path)
        missing = [k for k in keys if not isinstance(data, dict) or k not in data]
        if missing:
            raise DamagedRunError(path, f"not a whole {name}: no {', '.join(missing)}")
    for name in (LOSSES, CURVE):
        read_table(run_dir / name)
    if (run_dir / MODEL).exists():
        load_model(run_dir / MODEL)
    if (run_dir / DATA).exists():
        TransitionDataset.load(run_dir / DATA)
