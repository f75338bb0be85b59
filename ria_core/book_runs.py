"""Train the book's shared models before the build, several at once.

The chapters train their models through :func:`ria_core.runs.cached_run`, one after the other
in one kernel, so a build would use one core of a multi-core machine for most of its time.
``make book`` first runs

    python -m ria_core.book_runs --jobs 2

which fills the same cache with the same runs in parallel processes; the chapters then reload
them. A run missing from :data:`BOOK_RUNS` is not an error: the chapter that needs it trains it
itself, only more slowly. The book preset pins ``threads=1``, so a model is bit for bit the same
whether this module or a chapter trained it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from joblib import Parallel, delayed

from ria_core.config import SCALES, Config, cache_dir, current_scale
from ria_core.runs import cached_run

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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scale", choices=SCALES, default=None, help="default: RIA_SCALE or book")
    p.add_argument("--jobs", type=int, default=2, help="runs trained at once (default 2)")
    args = p.parse_args(argv)
    if args.jobs < 1:
        p.error(f"--jobs must be a positive integer, got {args.jobs}")
    done = prefetch(args.scale, args.jobs)
    print(f"book runs ready: {', '.join(done)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
