"""What one ``returns`` run costs, phase by phase: the measurement behind its protocol.

The returns protocol must fit one pendulum run (collection, training, evaluation) into 20
minutes of a 2-core machine. This runs the ``returns`` preset (pendulum, ``--method``, seed 0)
for ``--iterations`` iterations (default 2: the random collection of iteration 0 and one MPC
collection), each curve point on ``--curve-settings`` test settings, on one thread, and reads
each phase's seconds from the run's own clocks (``iterations.json``): the MPC collection of
5 episodes, the training of one iteration, one curve point, then the final evaluation on
every test setting and the cluster analysis. Every iteration after the first costs the same
(the same episodes, gradient steps and curve settings), so the figures project the cost of a
run of N iterations:

    cost(N) = N x (train + curve point) + (N - 1) x MPC collection + final evaluation + analysis

for N = 1..12, with and without a curve point in every iteration, against the budget.

    python bench/returns_cost.py            # about 10 minutes on a 2-core AMD EPYC, alone
    python bench/returns_cost.py --env halfcheetah   # the same protocol on HalfCheetah
    python bench/returns_cost.py --quick    # smoke networks and planner: checks the script

Writes ``bench/results/returns_cost.json`` (``returns_cost-ENV.json`` for another family,
``returns_cost-quick.json`` with ``--quick``). Run it on an otherwise idle machine: the figures
are wall-clock seconds. The budget of 20 minutes is pendulum's; another family's projection is
read against the issue's hour per run.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import torch

from ria_core.experiment.evaluation import projected_run_seconds
from ria_core.experiment.run_folder import ITERATIONS
from ria_core.experiment.runs import code_version, run
from ria_core.experiment.verify import processor
from ria_core.method.config import Config

BUDGET_MINUTES = 20.0
"""One pendulum run's budget (collection, training and evaluation), with 2 cores to itself."""


def project(phases: dict[str, float], iterations: int, curve: bool, env: str = "pendulum") -> float:
    """Seconds of a run of ``iterations`` iterations, from the seconds per phase (see above),
    with a curve point after every iteration or none (``projected_run_seconds``)."""
    config = Config.for_scale("returns", env=env, iterations=iterations, curve_every=1)
    return projected_run_seconds(phases, config.replace(return_curve=curve, curve_settings=None))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="pendulum")
    p.add_argument("--method", default="ria")
    p.add_argument("--iterations", type=int, default=2)
    p.add_argument("--curve-settings", type=int, default=4)
    p.add_argument("--quick", action="store_true", help="smoke networks and planner")
    args = p.parse_args()
    if args.iterations < 2:
        p.error(f"--iterations must be at least 2 (one MPC collection), got {args.iterations}")
    config = Config.for_scale(
        "returns", env=args.env, method=args.method, iterations=args.iterations
    )
    # A curve point after every iteration measured here (the preset plans fewer: curve_every).
    config = config.replace(curve_settings=args.curve_settings, curve_every=1)
    if args.quick:
        smoke = Config.for_scale("smoke")
        config = config.replace(
            model=smoke.model,
            planner=smoke.planner,
            steps_per_epoch=5,
            episodes_per_iteration=2,
            analysis_episodes=1,
            heldout_test_episodes=1,
        )
    with tempfile.TemporaryDirectory() as tmp:
        # What `ria sweep --scale returns` does for one run: train with a return curve,
        # evaluate every test setting, analyse the contexts.
        t0 = time.perf_counter()
        metrics = run(config, Path(tmp) / "run", analyse=True)
        t1 = time.perf_counter()
        log = json.loads((Path(tmp) / "run" / ITERATIONS).read_text())
    later = log[1:]  # iteration 0 collects with random actions
    phases = {
        "MPC collection": sum(i["collect_seconds"] for i in later) / len(later),
        "train": sum(i["train_seconds"] for i in log) / len(log),
        "curve point": sum(i["return_seconds"] for i in log) / len(log),
        "final evaluation": metrics["wall_time"]["evaluate_returns"]
        + metrics["wall_time"]["evaluate_prediction"],
    }
    accounted = metrics["wall_time"]["train"] + phases["final evaluation"]
    phases["analysis"] = max(0.0, (t1 - t0) - accounted)  # the rest: the cluster analysis
    projection = {
        str(n): {
            "minutes with a curve point per iteration": project(phases, n, True, args.env) / 60,
            "minutes without curve points": project(phases, n, False, args.env) / 60,
        }
        for n in range(1, 13)
    }
    fits = [n for n in range(1, 13) if project(phases, n, True, args.env) / 60 <= BUDGET_MINUTES]
    out = {
        "command": "python bench/returns_cost.py"
        + ("" if args.env == "pendulum" else f" --env {args.env}")
        + (" --quick" if args.quick else ""),
        "env": args.env,
        "method": args.method,
        "protocol_minutes": projected_run_seconds(phases, Config.for_scale("returns", env=args.env))
        / 60,
        "iterations_run": args.iterations,
        "curve_settings": args.curve_settings,
        "test_settings": len(metrics["test_return"]["per_setting"]),
        "planner": config.to_dict()["planner"],
        "seconds": {
            **phases,
            "whole run, measured": t1 - t0,
        },
        "budget_minutes": BUDGET_MINUTES,
        "projection": projection,
        "most_iterations_within_budget_with_curve": max(fits) if fits else 0,
        "machine": platform.machine(),
        "processor": processor(),
        "date": datetime.date.today().isoformat(),
        "commit": code_version(),
        "cpus": os.cpu_count(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
    }
    name = "returns_cost" + ("" if args.env == "pendulum" else f"-{args.env}")
    name += "-quick.json" if args.quick else ".json"
    path = Path(__file__).parent / "results" / name
    path.write_text(json.dumps(out, indent=2))
    print(json.dumps(out["seconds"], indent=2))
    print(
        "most iterations within the budget, a curve point each:",
        out["most_iterations_within_budget_with_curve"],
    )


if __name__ == "__main__":
    main()
