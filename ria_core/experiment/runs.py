"""Run folders: train + evaluate into ``metrics.json``, a cache shared by the notebooks, sweeps.

A *run folder* holds ``config.json``, ``losses.csv``, ``curve.csv`` (when a learning curve is
recorded), ``model.pt``, ``data.npz``, ``train.json`` (written by
:func:`ria_core.experiment.training.train`), in a sweep ``analysis.json`` and its figures for
methods with a context (:func:`analyse_run`), and ``metrics.json`` (:func:`evaluate_run`).
The format itself (file names, tables, the layout of a folder of runs) is in
:mod:`ria_core.experiment.run_folder`.

What a user can trust about a run folder, whoever made it and however it was stopped:

* **No file is ever half-written.** Each is written whole to a temporary name in the folder and
  moved into place (:mod:`ria_core.files`).
* **``metrics.json`` marks a run complete, and it is written last**: :func:`run` (behind
  ``ria run`` and ``ria sweep``) writes it after every other file, the analysis included. A
  crash at any instant leaves either a complete run or a folder without ``metrics.json``,
  which is incomplete and which ``ria sweep`` does again. There is no separate marker file, so
  result folders written before these guarantees (``metrics.json`` and ``analysis.json``, the
  checkpoints not committed) read and count as complete as they always did.
* **Complete means whole.** :func:`is_complete`: ``config.json`` and ``metrics.json`` (and
  ``analysis.json`` when asked for) are there, and every file present is whole: its JSON parses
  into what it should, its tables parse, ``model.pt`` and ``data.npz`` load and pass their
  checksums. The checkpoints may be absent (result folders are committed without them). A
  damaged file makes the run incomplete; :func:`find_damage` names it in one line.
* **Loading runs no code**: ``model.pt`` is read with ``weights_only=True``, ``data.npz`` with
  ``allow_pickle=False``.
* **One writer per run folder.** :func:`run_lock` holds an ``fcntl`` lock on ``NAME.lock``
  beside the folder ``NAME`` (beside it, because redoing a run deletes the folder). ``ria
  sweep``, ``ria run`` and ``ria train`` take it, so two sweeps into one folder share the work.
  Lock files stay behind: deleting one would race with a process about to lock it. ``fcntl``
  locks hold on local file systems; on a network one, give each machine its own folder.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import torch

from ria_core.analysis.contexts import (
    collect_contexts,
    encode_contexts,
    measurement_episodes,
    save_contexts,
)
from ria_core.analysis.plots import plot_embedding, plot_pair_scores, plot_similarity_boxes
from ria_core.analysis.run_scores import anchor_label, context_report, pair_matrices
from ria_core.experiment.evaluation import (
    ReturnCurve,
    error_summary,
    evaluate_returns,
    final_curve_point,
    measurement_data,
    open_loop_errors,
    prediction_error,
    returns_seed,
    transition_errors,
)
from ria_core.experiment.run_folder import (
    ANALYSIS,
    CONFIG,
    CONTEXTS,
    DATA,
    METRICS,
    MODEL,
    PAIR_SCORES_FIGURE,
    PCA_FIGURE,
    SIMILARITY_FIGURE,
    TRAIN,
    TSNE_FIGURE,
    TrainResult,
    check_run_files,
    load_run,
    read_config,
    write_analysis,
    write_metrics,
)
from ria_core.experiment.training import train, use_tf32
from ria_core.files import (
    DamagedRunError,
    atomic_write,
    read_json,
    remove_temporaries,
)
from ria_core.method.config import Config, cache_dir
from ria_core.method.methods import get_method
from ria_core.planning import resolve_precision


def _git(*args: str) -> str:
    root = Path(__file__).resolve().parents[2]
    return subprocess.run(
        ["git", *args], cwd=root, capture_output=True, text=True, check=True
    ).stdout.strip()


def _code_state() -> tuple[str, bool | None]:
    try:
        commit = _git("rev-parse", "HEAD")
        clean = not _git("status", "--porcelain", "--", "ria_core", "bench", "pyproject.toml")
    except (OSError, subprocess.CalledProcessError):
        return "unknown", None
    return commit, clean


# The code a process runs is the code it imported: a run that lasts an hour records the tree as
# it was when this module was imported, not after later commits or edits to the checkout.
_CODE_AT_IMPORT = _code_state()


def provenance(result: TrainResult) -> dict[str, Any]:
    """Where a run comes from: the git ``commit`` of the code, whether the tree was ``clean``
    (no change to the library, the benchmarks or ``pyproject.toml``; None outside git), both
    read when this process imported ``ria_core.experiment.runs`` (the code it runs), and
    ``data_digest``, the hash of every transition it trained on
    (:meth:`ria_core.method.data.TransitionDataset.digest`): two runs of one seed that trained on
    the same data have the same digest, so a paired comparison can be checked to be paired."""
    commit, clean = _CODE_AT_IMPORT
    return {"commit": commit, "clean": clean, "data_digest": result.dataset.digest()}


def code_version() -> str:
    """The git commit of the working tree (``+dirty`` when it has changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "ria_core"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        return commit + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# Modules (paths inside the package) that cannot change what a trained and evaluated run holds:
# the CLI, the teaching aids, and the readers of stored results (nothing on the training or
# evaluation path imports them; the package face only re-exports). Editing them keeps the cache.
_NOT_IN_DIGEST = {
    "__init__.py",
    "paper.py",
    "experiment/cli.py",
    "experiment/sweep.py",
    "experiment/report.py",
    "experiment/results.py",
    "experiment/robustness.py",
    "teaching/notebook_pairs.py",
    "teaching/exercises.py",
    "teaching/causal.py",
    "teaching/mi.py",
    # The course's pages and grading, and the reading room's findings, control and research
    # record: nothing that trains or evaluates imports them (tests/test_runs.py checks).
    "teaching/lessons.py",
    "teaching/pipeline.py",
    "teaching/book_path.py",
    "teaching/chapter_times.py",
    "teaching/student_edition.py",
    "teaching/grading.py",
    "experiment/control.py",
    "experiment/findings.py",
    "experiment/record_ablations.py",
    "experiment/record_design.py",
    "experiment/record_earlier.py",
    "experiment/record_hc_returns.py",
    "experiment/record_mujoco.py",
    "experiment/record_rerun.py",
    "experiment/record_returns.py",
    "experiment/record_text.py",
}


@functools.cache
def code_digest() -> str:
    """A hash of the library source that training and evaluation depend on, so cached runs are
    never reused across code changes (the analysis package and the CLI are left out).

    Computed once per process: a long-running kernel keys its runs by the code it loaded, not
    by files edited on disk since."""
    root = Path(__file__).resolve().parents[1]  # the package
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] == "analysis" or rel.as_posix() in _NOT_IN_DIGEST:
            continue
        h.update(str(rel).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def evaluate_run(result: TrainResult, progress: bool = False, write: bool = True) -> dict[str, Any]:
    """Evaluate a trained run (returns, prediction errors, open-loop curve) and, when it has a
    run folder and ``write``, write ``metrics.json`` there (atomically).

    ``write=False`` leaves the writing to the caller, which :func:`run` does to write
    ``metrics.json`` after the analysis: it is the file that marks a run complete."""
    config = result.config
    t0 = time.perf_counter()
    returns = None
    curve = [r for r in result.iterations if "test_return" in r]
    # validate(): return_curve implies eval_returns. The curve's last point is this evaluation
    # unless the curve plans on fewer settings (curve_settings) or skips the last iteration
    # (curve_every > 1).
    if (
        config.return_curve
        and curve
        and config.curve_settings is None
        and curve[-1]["iteration"] == result.iterations[-1]["iteration"]
    ):
        returns = curve[-1]["test_return"]
    elif config.eval_returns:
        returns, _ = evaluate_returns(
            result.model, config, seed=returns_seed(config), progress=progress
        )
    t_returns = time.perf_counter() - t0
    t0 = time.perf_counter()
    test_data = measurement_data(config, "test", seed=config.seed + 20_000)
    train_data = measurement_data(config, "train", seed=config.seed + 30_000)
    detail = None
    if config.measurement == "balanced":
        errors = {
            "test": transition_errors(result.model, test_data),
            "train": transition_errors(result.model, train_data),
        }
        one_step = {split: float(e["raw"].mean()) for split, e in errors.items()}
        detail = {split: error_summary(e) for split, e in errors.items()}
    else:
        one_step = {
            "test": prediction_error(result.model, test_data),
            "train": prediction_error(result.model, train_data),
        }
    metrics = {
        "env": config.env,
        "method": config.method,
        "seed": config.seed,
        "scale": config.scale,
        "test_return": returns,
        "prediction_error": one_step,
        "open_loop_error": {
            "test": open_loop_errors(result.model, test_data, config.open_loop_horizon),
            "train": open_loop_errors(result.model, train_data, config.open_loop_horizon),
        },
        "wall_time": {
            "train": result.wall_time,
            "evaluate_returns": t_returns,
            "evaluate_prediction": time.perf_counter() - t0,
        },
        "curve": result.curve,
        "code_version": code_version(),
        "planner_precision": resolve_precision(
            config.planner.precision, next(result.model.parameters()).device
        ),
        "matmul_tf32": use_tf32(next(result.model.parameters()).device),
        "config": config.to_dict(),
    }
    if detail is not None:
        metrics["prediction_error_detail"] = detail
    if curve:
        metrics["return_curve"] = [
            {
                "iteration": r["iteration"],
                "transitions": r["transitions"],
                "test_return": r["test_return"]["mean"],
                "test_return_std": r["test_return"]["std"],
                "settings": len(r["test_return"]["per_setting"]),
            }
            for r in curve
        ]
        if config.curve_every > 1:
            metrics["return_curve"].append(
                final_curve_point(config, returns, result.iterations[-1]["transitions"])
            )
    metrics["provenance"] = provenance(result)
    if write and result.run_dir is not None:
        write_metrics(result.run_dir, metrics)
    return metrics


def run(
    config: Config,
    out: str | Path,
    force: bool = False,
    progress: bool = True,
    analyse: bool = False,
) -> dict:
    """Train (Algorithm 1 with MPC collection) and evaluate into the run folder ``out``.

    With ``analyse``, a method that learns a context also gets ``ria analyse``'s files. Then
    ``metrics.json`` is written, last, so that the folder counts as complete only once
    everything is in it. Refuses to touch a folder that holds another run unless ``force``.
    The caller holds :func:`run_lock` when other processes may write ``out`` too.
    """
    out = Path(out)
    prepare_run_dir(out, config, force)
    hook = ReturnCurve(config) if config.return_curve else None
    result = train(config, run_dir=out, progress=progress, on_iteration=hook)
    return _finish(result, analyse, progress)


def finish_trained(run_dir: Path, analyse: bool = False, progress: bool = True) -> dict:
    """Evaluate (and, with ``analyse``, analyse) the run trained in ``run_dir`` whose
    evaluation never ended (:func:`trained_not_evaluated`), from its checkpoint; write
    ``metrics.json`` last, as :func:`run` does.

    A sweep stopped after a run's training but before its ``metrics.json`` thus loses only the
    evaluation, not hours of training; the metrics are those :func:`run` would have written,
    since :func:`run` evaluates the same weights (``model.pt`` holds them exactly). A kill
    mid-write (of ``metrics.json``, say) left a temporary, which a retrained run would have lost
    with its folder; it is removed first. The caller holds :func:`run_lock`, so no live writer
    owns it.
    """
    remove_temporaries(run_dir)
    result = load_run(run_dir)
    if result.config.threads is not None:
        torch.set_num_threads(result.config.threads)  # as train() had, for the same float sums
    return _finish(result, analyse, progress)


def _finish(result: TrainResult, analyse: bool, progress: bool) -> dict:
    """Evaluate, analyse, then write ``metrics.json``, which marks the run complete."""
    out = result.run_dir
    metrics = evaluate_run(result, progress=progress, write=False)
    if analyse and get_method(result.config.method).uses_context:
        analyse_folder(out)
    write_metrics(out, metrics)
    return metrics


def trained_not_evaluated(run_dir: Path, config: Config) -> bool:
    """Whether ``run_dir`` holds a finished training of ``config`` (``train.json``, written when
    training ends, the checkpoint and the data, every file whole) without ``metrics.json``."""
    run_dir = Path(run_dir)
    return (
        not (run_dir / METRICS).exists()
        and _whole(run_dir, (CONFIG, TRAIN, MODEL, DATA))
        and stored_config_matches(run_dir / CONFIG, config)
    )


def analyse_run(
    result, out_dir: str | Path | None = None, episodes_per_setting: int = 2, seed: int = 0
) -> dict[str, Any]:
    """``ria analyse``: collect contexts, score them
    (:func:`ria_core.analysis.run_scores.context_report`) and write
    :data:`~ria_core.experiment.run_folder.ANALYSIS_FILES` into ``out_dir`` (default: the run
    folder), ``analysis.json`` last, so that a folder with an ``analysis.json`` has them all."""
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir if out_dir is not None else result.run_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if result.config.measurement == "balanced":
        # The episodes of the learning curve's probes: its last point equals these scores.
        contexts = encode_contexts(
            result.model,
            result.config.env,
            measurement_episodes(result.config),
            result.config.analysis_contexts,
        )
    else:
        contexts = collect_contexts(
            result, "both", episodes_per_setting=episodes_per_setting, seed=seed
        )
    Z, labels, _ = contexts
    pairs = pair_matrices(result, Z, seed)
    report = context_report(result, contexts, seed=seed, pairs=pairs)
    report["method"] = result.config.method
    report["env"] = result.config.env

    def save(fig, name: str) -> None:
        with atomic_write(out_dir / name, "wb") as fh:
            fig.savefig(fh, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)

    # The contexts themselves (small: a few hundred rows of z_hat), so that figures and new
    # analyses of a stored run need no checkpoint.
    with atomic_write(out_dir / CONTEXTS, "wb") as fh:
        save_contexts(contexts, fh)
    for method, name in (("pca", PCA_FIGURE), ("tsne", TSNE_FIGURE)):
        fig = plot_embedding(
            Z,
            labels,
            method=method,
            is_test=contexts.is_test,
            label_names=contexts.names,
            seed=seed,
            title=f"{result.config.method}: {method.upper()} of z_hat",
        )
        save(fig, name)
    anchor = anchor_label(contexts)
    _, w, scores = pairs
    first = int(np.flatnonzero(labels == anchor)[0])
    keep = np.arange(len(Z)) != first
    fig = plot_similarity_boxes(
        w[first][keep],
        labels[keep],
        anchor,
        label_names=contexts.names,
        title=f"{result.config.method}: similarity w to an anchor ({contexts.names[anchor]})",
    )
    save(fig, SIMILARITY_FIGURE)
    same_env = labels[:, None] == labels[None, :]
    fig = plot_pair_scores(
        w if scores is None else scores,
        same_env,
        score_name="similarity w" if scores is None else "relational head score",
        title=f"{result.config.method}: pair scores",
    )
    save(fig, PAIR_SCORES_FIGURE)
    write_analysis(out_dir, report)  # last: see above
    return report


def analyse_folder(run_dir: Path) -> None:
    """``ria analyse`` of the run saved in ``run_dir`` (its figures, then ``analysis.json``)."""
    # From the saved checkpoint, so the analysis is the same whether the run was just trained
    # or is reloaded later.
    analyse_run(load_run(run_dir))


def prepare_run_dir(out: Path, config: Config, force: bool) -> None:
    """Make ``out`` ready for a new run of ``config`` (never overwrite without ``force``)."""
    if out.exists() and any(out.iterdir()):
        if not force:
            old = out / CONFIG
            if old.exists() and not stored_config_matches(old, config):
                raise FileExistsError(
                    f"{out} holds a run with a different config; choose another folder or "
                    "pass force=True (--force) to overwrite it"
                )
            raise FileExistsError(f"{out} already holds a run; pass force=True (--force)")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def stored_config_matches(path: Path, config: Config) -> bool:
    """Whether the ``config.json`` at ``path`` describes ``config`` (False when it is missing or
    damaged).

    The stored dict is read back through :meth:`Config.from_dict`, so a knob added to the
    library later, whose default reproduces the old behaviour, does not make old runs look
    different; a stored key the library no longer knows does. ``threads`` counts too: the
    thread count changes float sums, so it is part of what the run was.
    """
    try:
        stored = read_config(path)
    except (FileNotFoundError, DamagedRunError):
        return False
    return stored.to_dict() == config.to_dict()


def find_damage(run_dir: Path) -> DamagedRunError | None:
    """The error naming the first damaged file of ``run_dir``, or None when every file there is
    whole (or the folder is being rewritten by another process as we look)."""
    try:
        check_run_files(run_dir)
    except DamagedRunError as err:
        return err
    except FileNotFoundError:
        pass
    return None


def is_complete(run_dir: Path, config: Config | None = None, analysis: bool = False) -> bool:
    """Whether ``run_dir`` holds a finished, evaluated run (of ``config``, when given) whose
    files are all whole; with ``analysis``, one that has its ``analysis.json`` too.

    A folder that vanishes or changes while it is checked (another process redoing the run)
    is not complete.
    """
    needed = (CONFIG, METRICS, *((ANALYSIS,) if analysis else ()))
    return _whole(Path(run_dir), needed) and (
        config is None or stored_config_matches(Path(run_dir) / CONFIG, config)
    )


def complete_but_for_analysis(run_dir: Path, config: Config) -> bool:
    """Whether ``run_dir`` holds a complete run of ``config``, its ``analysis.json`` (missing or
    damaged) aside, with the checkpoint and data to analyse it."""
    needed = (CONFIG, METRICS, MODEL, DATA)
    return _whole(Path(run_dir), needed, skip=(ANALYSIS,)) and stored_config_matches(
        Path(run_dir) / CONFIG, config
    )


def _whole(run_dir: Path, needed: tuple[str, ...], skip: tuple[str, ...] = ()) -> bool:
    """Whether the files ``needed`` are in ``run_dir`` and every file there is whole."""
    if not all((run_dir / name).exists() for name in needed):
        return False
    try:
        check_run_files(run_dir, skip)
    except (DamagedRunError, FileNotFoundError):
        return False
    return True


@contextmanager
def run_lock(run_dir: Path, wait: bool = True) -> Iterator[bool]:
    """Hold the lock of the run folder ``run_dir`` for the ``with`` block.

    Yields True once the lock is held (after waiting for another holder, with ``wait``), or
    False at once when ``wait`` is False and another process holds it. The lock is released
    when the block ends, and by the operating system when the process dies, however it dies.
    """
    run_dir = Path(run_dir)
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(run_dir.parent / f"{run_dir.name}.lock", "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held = False
        else:
            held = True
        yield held


def cached_run(
    config: Config, evaluate: bool = True, progress: bool = True
) -> tuple[TrainResult, dict | None]:
    """Train (and evaluate) ``config`` once per code version; later calls reload the result.

    The notebooks of one book build share their trained models through this cache, which lives
    in ``RIA_CACHE_DIR`` (``make`` sets it to ``.ria_cache/`` in the repository). A cached run
    whose files are damaged is trained again.
    """
    key = f"{config.env}-{config.method}-seed{config.seed}-{config.digest()}-{code_digest()}"
    run_dir = cache_dir() / key
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    loaded = _load_cached(run_dir, evaluate)
    if loaded is not None:
        return loaded  # finished: no waiting
    # One process trains a given run; others (parallel notebooks) wait for it, then reload.
    with open(run_dir.parent / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        loaded = _load_cached(run_dir, evaluate)
        if loaded is not None:
            return loaded
        result = None
        if (run_dir / TRAIN).exists():  # trained, not yet evaluated
            try:
                result = load_run(run_dir)
            except DamagedRunError:
                result = None
        if result is None:
            if run_dir.exists():
                shutil.rmtree(run_dir)  # a run that died half-way, or a damaged one: again
            result = train(config, run_dir=run_dir, progress=progress)
        metrics = evaluate_run(result) if evaluate else None
        return result, metrics


def _load_cached(run_dir: Path, evaluate: bool) -> tuple[TrainResult, dict | None] | None:
    """The finished cached run in ``run_dir``, or None when it is not there or is damaged."""
    done = run_dir / (METRICS if evaluate else TRAIN)
    if not done.exists():
        return None
    try:
        result = load_run(run_dir)
        metrics = read_json(run_dir / METRICS) if evaluate else None
    except (DamagedRunError, FileNotFoundError):
        return None
    return result, metrics
