"""Wall time of one study run: training, prediction errors and the cluster analysis.

The budget of the ``study`` scale is at most 5 minutes for one pendulum run on 2 cores. This
times the parts of exactly what ``ria sweep --scale study`` does for one run:

    python bench/study_run.py --method ria --env pendulum

Writes ``bench/results/study_run-ENV-METHOD.json``. Run it on an otherwise idle machine (the
figure is meaningless while a sweep shares the cores).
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

from ria_core.experiment.runs import analyse_run, code_version, evaluate_run
from ria_core.experiment.training import train
from ria_core.experiment.verify import processor
from ria_core.method.config import Config


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--method", default="ria")
    p.add_argument("--env", default="pendulum")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    config = Config.for_scale("study", env=args.env, method=args.method, seed=args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = train(config, run_dir=Path(tmp), progress=True)
        t1 = time.perf_counter()
        metrics = evaluate_run(result)
        t2 = time.perf_counter()
        analyse_run(result)
        t3 = time.perf_counter()
    steps = sum(int(r["steps"]) for r in result.losses)
    out = {
        "command": f"python bench/study_run.py --method {args.method} --env {args.env}",
        "env": args.env,
        "method": args.method,
        "gradient_steps": steps,
        "seconds": {
            "train (incl. collection and learning-curve probes)": t1 - t0,
            "prediction errors": t2 - t1,
            "analysis": t3 - t2,
            "total": t3 - t0,
        },
        "seconds_per_step": (t1 - t0) / steps,
        "final": {"pred_error_test": metrics["prediction_error"]["test"]},
        "machine": platform.machine(),
        "processor": processor(),
        "measurement": config.measurement,
        "date": datetime.date.today().isoformat(),
        "commit": code_version(),
        "cpus": os.cpu_count(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
    }
    path = Path(__file__).parent / "results" / f"study_run-{args.env}-{args.method}.json"
    path.write_text(json.dumps(out, indent=2))
    print(json.dumps(out["seconds"], indent=2))


if __name__ == "__main__":
    main()
