"""Time per gradient step: RIA (prediction + relation + dist, with the ACDE) vs prediction only.

Paper settings: batch 128, ensemble of 5, 4 x 200 swish, z injected late. The ACDE is timed
exact (all states, all members) and subsampled (the book preset: 32 states, one member per
step). Prints a table and writes ``bench/results/ria_step.json``.

    python bench/ria_step.py [--repeats 20] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

from ria_core import Config
from ria_core.experiment.training import use_tf32
from ria_core.method.data import SegmentSampler, TransitionDataset
from ria_core.method.factory import action_bounds, build_model, resolve_device
from ria_core.method.methods import METHODS, MethodSpec
from ria_core.method.objective import compute_losses
from ria_core.method.rollout import RandomPolicy, collect

PREDICTION_ONLY = MethodSpec(
    "prediction_only",
    "the RIA model trained on the prediction loss alone",
    uses_context=True,
    z_injection="late",
    relation="none",
    dist="none",
)


def make_stepper(config: Config, method: MethodSpec, data, n_batches: int):
    """A fresh model, its optimiser and ``n_batches`` batches, on ``config.device``; returns
    ``(step, batches)``, where ``step(batch)`` is one full gradient step of ``method``."""
    device = resolve_device(config.device)
    use_tf32(device)
    torch.manual_seed(0)
    model = build_model(config.replace(method="ria"))
    model.fit_normalizers(data)
    model.to(device)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sampler = SegmentSampler(
        data, config.batch_size, config.segments_per_trajectory, np.random.default_rng(0)
    )
    batches = [data.batch(sampler.sample_index(), device=device) for _ in range(n_batches)]

    def step(batch):
        terms = compute_losses(model, batch, method, config)
        opt.zero_grad()
        terms["total"].backward()
        opt.step()

    return step, batches


def synchronize(device: str) -> None:
    """Wait for the GPU's queued work, so that a wall-clock time covers it (no-op on a CPU)."""
    if resolve_device(device).type == "cuda":
        torch.cuda.synchronize()


def time_steps(config: Config, method: MethodSpec, data, repeats: int) -> float:
    """Mean seconds per gradient step over ``repeats`` steps, after 3 warm-up steps."""
    step, batches = make_stepper(config, method, data, repeats + 3)
    for b in batches[:3]:
        step(b)
    synchronize(config.device)
    start = time.perf_counter()
    for b in batches[3:]:
        step(b)
    synchronize(config.device)
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    paper = Config.for_scale("paper")
    low, high = action_bounds("pendulum")
    data = TransitionDataset(history_len=paper.model.history_len)
    data.add(collect("pendulum", "train", 20, RandomPolicy(low, high, seed=0), seed=0))
    cases = {
        "prediction only": (paper, PREDICTION_ONLY),
        "ria, exact ACDE (128 states, 5 members)": (paper, METHODS["ria"]),
        "ria, ACDE 32 states x 1 member (book)": (
            paper.replace(acde_states=32, acde_members=1),
            METHODS["ria"],
        ),
        "ria, ACDE 64 states x 1 member": (
            paper.replace(acde_states=64, acde_members=1),
            METHODS["ria"],
        ),
    }
    rows = {name: time_steps(cfg, m, data, args.repeats) for name, (cfg, m) in cases.items()}
    base = rows["prediction only"]
    print(f"{'case':45s} {'s/step':>9s} {'x pred':>7s}")
    for name, t in rows.items():
        print(f"{name:45s} {t:9.4f} {t / base:7.2f}")
    out = Path(__file__).parent / "results" / "ria_step.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "seconds_per_step": rows,
                "ratio_to_prediction_only": {k: v / base for k, v in rows.items()},
                "batch_size": paper.batch_size,
                "ensemble_size": paper.model.ensemble_size,
                "torch": torch.__version__,
                "threads": torch.get_num_threads(),
                "machine": platform.machine(),
                "repeats": args.repeats,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
