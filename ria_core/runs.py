"""Run folders: train + evaluate into ``metrics.json``, a cache shared by the notebooks, sweeps.

A *run folder* holds ``config.json``, ``losses.csv``, ``model.pt``, ``data.npz``,
``train.json`` (written by :func:`ria_core.training.train`) and ``metrics.json`` (written by
:func:`evaluate_run`). A run is *complete* when ``metrics.json`` exists.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

from ria_core.config import Config, cache_dir
from ria_core.planning import resolve_precision
from ria_core.training import TrainResult, load_run, train


def code_version() -> str:
    """The git commit of the working tree (``+dirty`` when it has changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[1]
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


# Modules that cannot change what a trained and evaluated run holds; editing them keeps the cache.
_NOT_IN_DIGEST = {"cli.py", "sweep.py", "notebook_pairs.py", "paper.py", "causal.py", "mi.py"}


@functools.cache
def code_digest() -> str:
    """A hash of the library source that training and evaluation depend on, so cached runs are
    never reused across code changes (the analysis package and the CLI are left out).

    Computed once per process: a long-running kernel keys its runs by the code it loaded, not
    by files edited on disk since."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] == "analysis" or rel.name in _NOT_IN_DIGEST:
            continue
        h.update(str(rel).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def evaluate_run(result: TrainResult, progress: bool = False) -> dict[str, Any]:
    """Evaluate a trained run (returns, prediction errors, open-loop curve) and, when it has a
    run folder, write ``metrics.json`` there."""
    from ria_core.evaluation import (
        evaluate_returns,
        heldout_data,
        open_loop_errors,
        prediction_error,
    )

    config = result.config
    t0 = time.perf_counter()
    returns = None
    if config.eval_returns:
        returns, _ = evaluate_returns(
            result.model, config, seed=config.seed + 10_000, progress=progress
        )
    t_returns = time.perf_counter() - t0
    t0 = time.perf_counter()
    test_data = heldout_data(config, "test", seed=config.seed + 20_000)
    train_data = heldout_data(config, "train", seed=config.seed + 30_000)
    metrics = {
        "env": config.env,
        "method": config.method,
        "seed": config.seed,
        "scale": config.scale,
        "test_return": returns,
        "prediction_error": {
            "test": prediction_error(result.model, test_data),
            "train": prediction_error(result.model, train_data),
        },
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
        "config": config.to_dict(),
    }
    if result.run_dir is not None:
        (result.run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


def run(config: Config, out: str | Path, force: bool = False, progress: bool = True) -> dict:
    """Train (Algorithm 1 with MPC collection) and evaluate into the run folder ``out``.

    Refuses to touch a folder that holds another run unless ``force``.
    """
    out = Path(out)
    prepare_run_dir(out, config, force)
    result = train(config, run_dir=out, progress=progress)
    return evaluate_run(result, progress=progress)


def prepare_run_dir(out: Path, config: Config, force: bool) -> None:
    """Make ``out`` ready for a new run of ``config`` (never overwrite without ``force``)."""
    if out.exists() and any(out.iterdir()):
        if not force:
            old = out / "config.json"
            if old.exists() and not stored_config_matches(old, config):
                raise FileExistsError(
                    f"{out} holds a run with a different config; choose another folder or "
                    "pass force=True (--force) to overwrite it"
                )
            raise FileExistsError(f"{out} already holds a run; pass force=True (--force)")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def stored_config_matches(path: Path, config: Config) -> bool:
    """Whether the ``config.json`` at ``path`` describes ``config``.

    The stored dict is read back through :meth:`Config.from_dict`, so a knob added to the
    library later, whose default reproduces the old behaviour, does not make old runs look
    different; a stored key the library no longer knows does. ``threads`` is ignored: it is how
    fast a run went (``ria sweep --jobs`` sets it), not what the run was.
    """
    try:
        stored = Config.from_dict(json.loads(path.read_text()))
    except (TypeError, ValueError):
        return False
    return stored.replace(threads=None).to_dict() == config.replace(threads=None).to_dict()


def is_complete(run_dir: Path, config: Config | None = None) -> bool:
    """Whether ``run_dir`` holds a finished, evaluated run (of ``config``, when given)."""
    if not (run_dir / "metrics.json").exists() or not (run_dir / "config.json").exists():
        return False
    return config is None or stored_config_matches(run_dir / "config.json", config)


def cached_run(
    config: Config, evaluate: bool = True, progress: bool = True
) -> tuple[TrainResult, dict | None]:
    """Train (and evaluate) ``config`` once per code version; later calls reload the result.

    The notebooks of one book build share their trained models through this cache, which lives
    in ``RIA_CACHE_DIR`` (``make`` sets it to ``.ria_cache/`` in the repository).
    """
    key = f"{config.env}-{config.method}-seed{config.seed}-{config.digest()}-{code_digest()}"
    run_dir = cache_dir() / key
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    if (run_dir / ("metrics.json" if evaluate else "train.json")).exists():
        return _cached_run_locked(config, run_dir, evaluate, progress)  # finished: no waiting
    # One process trains a given run; others (parallel notebooks) wait for it, then reload.
    with open(run_dir.parent / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        return _cached_run_locked(config, run_dir, evaluate, progress)


def _cached_run_locked(
    config: Config, run_dir: Path, evaluate: bool, progress: bool
) -> tuple[TrainResult, dict | None]:
    done = run_dir / ("metrics.json" if evaluate else "train.json")
    if done.exists():
        result = load_run(run_dir)
        metrics = json.loads((run_dir / "metrics.json").read_text()) if evaluate else None
        return result, metrics
    if (run_dir / "train.json").exists():
        result = load_run(run_dir)
    else:
        if run_dir.exists():
            shutil.rmtree(run_dir)  # a run that died half-way: start it again
        result = train(config, run_dir=run_dir, progress=progress)
    metrics = evaluate_run(result) if evaluate else None
    return result, metrics
