"""How many gradient steps does a study run need? Learning curves of long pilot runs.

Trains pendulum pilot runs at the ``study`` preset but with ``--epochs`` epochs of 100 steps
(default 60: twice the preset's budget) and records the learning curve (train/test/pooled ARI
of the contexts, train/test prediction error) at ``--points`` evenly spaced points. The study
budget (``ria_core.method.config.STUDY_EPOCHS``) is chosen where these curves have flattened. Also
times the run, for the 5-minute budget of one study run on 2 cores.

    python bench/study_budget.py --methods ria,ria_symmetric,no_intervention --jobs 1

Writes ``bench/results/study_budget.json`` and the pilot run folders under ``--out``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import torch
from joblib import Parallel, delayed

from ria_core.experiment.runs import run
from ria_core.method.config import Config


def pilot(method: str, seed: int, epochs: int, points: int, out: Path, threads: int | None):
    config = Config.for_scale(
        "study",
        env="pendulum",
        method=method,
        seed=seed,
        epochs_per_iteration=epochs,
        curve_points=points,
        threads=threads,
    )
    t0 = time.perf_counter()
    metrics = run(config, out / f"{method}-seed{seed}", force=True, progress=False)
    return {
        "method": method,
        "seed": seed,
        "wall_seconds": time.perf_counter() - t0,
        "train_seconds": metrics["wall_time"]["train"],
        "curve": metrics["curve"],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--methods", default="ria,ria_symmetric,no_intervention")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--points", type=int, default=12)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out", default="runs/study_budget")
    args = p.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    threads = 1 if args.jobs > 1 else None
    rows = Parallel(n_jobs=args.jobs)(
        delayed(pilot)(m, args.seed, args.epochs, args.points, Path(args.out), threads)
        for m in methods
    )
    result = {
        "command": "python bench/study_budget.py "
        + " ".join(f"--{k} {v}" for k, v in vars(args).items()),
        "machine": platform.machine(),
        "torch": torch.__version__,
        "threads": threads or torch.get_num_threads(),
        "jobs": args.jobs,
        "runs": rows,
    }
    path = Path(__file__).parent / "results" / "study_budget.json"
    path.write_text(json.dumps(result, indent=2))
    for r in rows:
        last = r["curve"][-1]
        print(
            f"{r['method']}: {r['train_seconds']:.0f} s training, final ARI train "
            f"{last['ari_train']:.3f}, test error {last['pred_error_test']:.4f}"
        )


if __name__ == "__main__":
    main()
