"""Prepare a book build on several cores: the shared models, then the notebooks.

Jupyter Book executes the notebooks one after the other, and the chapters train their models
through :func:`ria_core.experiment.runs.cached_run` in one kernel, so a build would use one core of
a multi-core machine for most of its time. ``make book`` first runs

    python -m ria_core.teaching.book_runs --jobs 2 --notebooks book/notebooks --cache CACHE

which (1) fills the run cache with the runs of :data:`BOOK_RUNS`, ``--jobs`` at a time, and
(2) executes the notebooks, ``--jobs`` at a time, into the build's jupyter-cache (``CACHE``),
from which Jupyter Book (``execute_notebooks: cache``) takes their outputs. ``make`` empties that
cache before each build, so every notebook is still executed by every build, at the build's
scale. A notebook that fails here is left out of the cache: the build then executes it again and
reports its error with the traceback, as it would without this step.

A run missing from :data:`BOOK_RUNS` is not an error: the chapter that needs it trains it itself,
only more slowly (two notebooks that need it wait for each other: ``cached_run`` locks the run).
The book preset pins ``threads=1``, so a model is bit for bit the same whether this module or a
chapter trained it.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from joblib import Parallel, delayed

from ria_core.experiment.runs import cached_run
from ria_core.method.config import SCALES, Config, cache_dir, current_scale

BOOK_RUNS: dict[str, bool] = {
    "ria": True,
    "no_intervention": True,
    "true_label": True,
    "ria_symmetric": False,
    "cadm": False,
    "tmcl": False,
}
"""The pendulum runs (seed 0) that chapters 3-8 share, and whether a chapter evaluates them
(returns and prediction errors: chapters 5, 6 and 8) or only reads their contexts (4 and 7)."""


def _one(config: Config, evaluate: bool, cache: str) -> str:
    # A worker process of an earlier call may still run with another cache folder.
    os.environ["RIA_CACHE_DIR"] = cache
    cached_run(config, evaluate=evaluate, progress=False)
    return config.method


def prefetch(
    scale: str | None = None, jobs: int = 2, runs: dict[str, bool] | None = None
) -> list[str]:
    """Train (and evaluate) the runs of ``runs`` (default :data:`BOOK_RUNS`) into the run cache.

    ``runs`` maps a method to whether its run is evaluated too; each run is the preset of
    ``scale`` (default: ``RIA_SCALE``) for that method, pendulum, seed 0, which is what the
    chapters ask for. Runs already in the cache (``RIA_CACHE_DIR``) are reloaded, not
    retrained. Returns the methods in the order they were given to the workers.
    """
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    scale = scale or current_scale()
    runs = BOOK_RUNS if runs is None else runs
    configs = [(Config.for_scale(scale, method=m), ev) for m, ev in runs.items()]
    # The longest runs first (TMCL, then the evaluated ones), so the last to start are short.
    configs.sort(key=lambda item: (item[0].method != "tmcl", not item[1]))
    cache = str(Path(cache_dir()).resolve())
    return Parallel(n_jobs=jobs, backend="loky")(delayed(_one)(c, ev, cache) for c, ev in configs)


NOTEBOOK_TIMEOUT = 1800
"""Seconds a notebook cell may run, as ``execute.timeout`` in ``book/_config.yml``."""


THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that set a notebook kernel's torch (and BLAS) thread count."""


def kernel_threads(jobs: int) -> int:
    """Threads for each notebook kernel when ``jobs`` run at once: the cores shared out, at
    least one. Two kernels of two threads each on two cores run far slower than two of one:
    their threads wait on each other (a build measured chapter 4 at 42 s and at 118 s)."""
    return max(1, (os.cpu_count() or 1) // jobs)


def _execute(path: str, timeout: int, threads: int) -> tuple[str, object, float, str | None]:
    """Execute the notebook at ``path`` in its folder, its kernel on ``threads`` threads;
    (path, notebook, seconds, error or None)."""
    import nbformat
    from jupyter_cache.executors.utils import single_nb_execution

    for name in THREAD_VARIABLES:  # the kernel inherits this process's environment
        os.environ[name] = str(threads)

    notebook = nbformat.read(path, as_version=4)
    result = single_nb_execution(
        notebook, cwd=str(Path(path).parent), timeout=timeout, allow_errors=False
    )
    return path, result.nb, result.time, result.exc_string if result.err else None


def execute_notebooks(
    notebooks: list[Path], cache: Path, jobs: int = 2, timeout: int = NOTEBOOK_TIMEOUT
) -> dict[str, float | None]:
    """Execute ``notebooks``, ``jobs`` at a time, into the jupyter-cache at ``cache``.

    The longest notebooks (by file size, a fair proxy here) start first, each kernel on
    :func:`kernel_threads` threads. Returns, per notebook
    path, the seconds it took, or None for one that failed (it is not cached; the book build
    executes it again and reports the error). Only this process writes to the cache.
    """
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn

    missing = [str(p) for p in notebooks if not Path(p).is_file()]
    if missing:
        raise FileNotFoundError(f"no such notebook: {', '.join(missing)}")
    store = get_cache(str(cache))
    order = sorted((str(p) for p in notebooks), key=lambda p: -Path(p).stat().st_size)
    seconds: dict[str, float | None] = {}
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        threads = [kernel_threads(jobs)] * len(order)
        for path, notebook, took, error in pool.map(
            _execute, order, [timeout] * len(order), threads
        ):
            name = Path(path).name
            if error is not None:
                print(f"{name}: failed here; the book build will run it again and report it")
                seconds[path] = None
                continue
            record = store.add_nb_to_project(path)
            store.cache_notebook_bundle(
                CacheBundleIn(notebook, record.uri, data={"execution_seconds": took}),
                check_validity=False,
                overwrite=True,
            )
            print(f"{name}: executed in {took:.0f} s")
            seconds[path] = took
    return seconds


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scale", choices=SCALES, default=None, help="default: RIA_SCALE or book")
    p.add_argument("--jobs", type=int, default=2, help="runs and notebooks at once (default 2)")
    p.add_argument(
        "--notebooks", type=Path, default=None, help="folder of .ipynb files to execute as well"
    )
    p.add_argument(
        "--cache", type=Path, default=None, help="the build's jupyter-cache (with --notebooks)"
    )
    args = p.parse_args(argv)
    if args.jobs < 1:
        p.error(f"--jobs must be a positive integer, got {args.jobs}")
    if (args.notebooks is None) != (args.cache is None):
        p.error("--notebooks and --cache go together")
    if args.notebooks is not None and not args.notebooks.is_dir():
        p.error(f"--notebooks must be a folder, got {args.notebooks}")
    if args.scale is not None:
        os.environ["RIA_SCALE"] = args.scale  # the notebooks' kernels read the scale from here
    start = time.perf_counter()
    done = prefetch(args.scale, args.jobs)
    print(f"book runs ready: {', '.join(done)} ({time.perf_counter() - start:.0f} s)")
    if args.notebooks is not None:
        start = time.perf_counter()
        notebooks = sorted(args.notebooks.glob("*.ipynb"))
        seconds = execute_notebooks(notebooks, args.cache, args.jobs)
        failed = sum(s is None for s in seconds.values())
        print(
            f"notebooks executed: {len(seconds) - failed} of {len(seconds)} "
            f"({time.perf_counter() - start:.0f} s)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
