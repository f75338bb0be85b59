"""Wall time and peak memory of one pendulum ``ria run`` at paper scale, from measured parts.

A full paper-scale run takes hours on a 2-core CPU, so this script times its parts on the real
code and adds them up with the paper protocol's counts (20 iterations x 10 episodes of 200
steps, 50 epochs over all data so far, MPC collection from iteration 1, zero-shot evaluation
on every test setting):

- one gradient step of ``ria`` at the paper preset (exact ACDE), with the ACDE subsampled as
  in the book preset, and prediction-only, on a paper-sized dataset;
- one batched real step of MPC collection (10 environments) at paper CEM settings, float32
  and bfloat16;
- one batched real step of zero-shot evaluation (all test settings x episodes at once).

Prints the parts, the projected total and the peak resident memory of this process (which
holds the final paper-sized dataset and a paper-sized planning step), and writes
``bench/results/paper_run.json``.

    python bench/paper_run.py [--repeats 10] [--plan-steps 2]
    python bench/paper_run.py --validate     # also a real 2-iteration paper-scale run
    python bench/paper_run.py --device cuda  # on a GPU: writes bench/results/paper_run-cuda.json

``--validate`` checks the projection: it runs ``ria run`` for real at paper scale, cut to 2
iterations and 10 evaluation episodes (one per test setting, 10 settings), and prints its
wall time beside the time the same measured parts predict for that cut protocol.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import time
from pathlib import Path

import torch
from ria_step import PREDICTION_ONLY, synchronize, time_steps

from ria_core import Config
from ria_core.envs import get_family
from ria_core.experiment.evaluation import pick_settings
from ria_core.method.config import DEVICES
from ria_core.method.data import TransitionDataset
from ria_core.method.factory import action_bounds, build_model, make_agent, resolve_device
from ria_core.method.methods import METHODS
from ria_core.method.rollout import RandomPolicy, collect


def plan_step_seconds(config: Config, n_envs: int, steps: int, split: str, warmup: bool) -> float:
    """Seconds per batched real step of MPC for ``n_envs`` environments."""
    torch.manual_seed(0)
    model = build_model(config).to(resolve_device(config.device)).eval()
    agent = make_agent(model, config, seed=0)
    if warmup:
        collect(config.env, split, n_envs, agent, seed=0, max_steps=1)
    synchronize(config.device)
    start = time.perf_counter()
    collect(config.env, split, n_envs, agent, seed=0, max_steps=steps)
    synchronize(config.device)
    return (time.perf_counter() - start) / steps


def validate(paper: Config, step_s: dict, plan_s: dict, ep_len: int) -> dict:
    """A real paper-scale run cut to 2 iterations and 10 evaluation episodes, against the
    projection of the same cut protocol from the measured parts."""
    import tempfile

    from ria_core.experiment.runs import run
    from ria_core.planning import resolve_precision

    cut = paper.replace(iterations=2, eval_settings=10, eval_episodes_per_setting=1)
    precision = resolve_precision(cut.planner.precision, resolve_device(cut.device))
    steps = cut.gradient_steps(ep_len)
    collect_s = plan_s[precision]["collect (10 envs)"]
    projected = {
        "training": steps * step_s["ria, exact ACDE (paper preset)"],
        "MPC collection": (cut.iterations - 1) * ep_len * collect_s,
        "evaluation": ep_len * collect_s,  # 10 environments, as the collection step
    }
    projected["total"] = sum(projected.values())
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        metrics = run(cut, Path(tmp) / "run", progress=True)
        actual = time.perf_counter() - start
    print(f"validation ({cut.iterations} iterations, 10 evaluation episodes, {precision}):")
    print(f"  projected {projected['total']:.0f} s, measured {actual:.0f} s")
    print(f"  measured parts: {metrics['wall_time']}")
    return {
        "config": cut.to_dict(),
        "projected_seconds": projected,
        "measured_seconds": actual,
        "wall_time": metrics["wall_time"],
        "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="gradient steps timed per case")
    parser.add_argument("--plan-steps", type=int, default=2, help="real steps timed per case")
    parser.add_argument("--validate", action="store_true", help="also a real 2-iteration run")
    parser.add_argument("--device", default="cpu", choices=DEVICES)
    parser.add_argument(
        "--scale",
        default="paper",
        help="preset whose protocol is timed and projected; a small one (smoke) checks this "
        "script in seconds",
    )
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()

    paper = Config.for_scale(args.scale, env="pendulum", method="ria", device=args.device)
    device = resolve_device(paper.device)
    spec = get_family("pendulum")
    ep_len = spec.episode_length
    low, high = action_bounds("pendulum")
    # The dataset of the last iteration: what training and memory face at the end of a run.
    data = TransitionDataset(history_len=paper.model.history_len)
    data.add(
        collect(
            "pendulum",
            "train",
            paper.iterations * paper.episodes_per_iteration,
            RandomPolicy(low, high, seed=0),
            seed=0,
        )
    )

    step_cases = {
        "ria, exact ACDE (paper preset)": (paper, METHODS["ria"]),
        "ria, ACDE 32 states x 1 member": (
            paper.replace(acde_states=32, acde_members=1),
            METHODS["ria"],
        ),
        "prediction only": (paper, PREDICTION_ONLY),
    }
    step_s = {name: time_steps(c, m, data, args.repeats) for name, (c, m) in step_cases.items()}
    grad_steps = paper.gradient_steps(ep_len)

    n_eval = len(pick_settings(paper, "test")) * paper.eval_episodes_per_setting
    plan_s: dict[str, dict[str, float]] = {}
    for precision in ("float32", "bfloat16"):
        cfg = paper.replace(planner={"precision": precision})
        plan_s[precision] = {
            "collect (10 envs)": plan_step_seconds(
                cfg, paper.episodes_per_iteration, args.plan_steps, "train", warmup=True
            ),
            # One step without a warm-up: it costs minutes, and first-call overheads are
            # negligible next to it (the collect case above already warmed the code paths).
            f"evaluate ({n_eval} envs)": plan_step_seconds(cfg, n_eval, 1, "test", warmup=False),
        }
    mpc_steps = (paper.iterations - 1) * math.ceil(paper.episodes_per_iteration / 10) * ep_len

    def project(step_case: str, precision: str) -> dict[str, float]:
        collect_s, eval_s = plan_s[precision].values()
        parts = {
            "training": grad_steps * step_s[step_case],
            "MPC collection": mpc_steps * collect_s,
            "evaluation": ep_len * eval_s,
        }
        parts["total"] = sum(parts.values())
        return parts

    projections = {
        f"{case} + {precision} planning": project(case, precision)
        for case in ("ria, exact ACDE (paper preset)", "ria, ACDE 32 states x 1 member")
        for precision in ("float32", "bfloat16")
    }
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    card = torch.cuda.get_device_name(device) if device.type == "cuda" else None
    gpu_peak_gib = torch.cuda.max_memory_allocated(device) / 2**30 if card else None

    print(f"device: {card or 'cpu'}")
    print(f"pendulum, {args.scale} protocol: {grad_steps} gradient steps, {mpc_steps} batched")
    print(f"MPC steps (10 envs), {ep_len} batched evaluation steps ({n_eval} envs)")
    print(f"torch threads: {torch.get_num_threads()}")
    for name, t in step_s.items():
        print(f"  gradient step, {name:38s} {t:8.4f} s")
    for precision, parts in plan_s.items():
        for name, t in parts.items():
            print(f"  real step, {name} {precision:9s}{'':8s} {t:8.3f} s")
    print(f"{'projection':58s} {'train':>7s} {'collect':>8s} {'eval':>7s} {'total h':>8s}")
    for name, p in projections.items():
        print(
            f"{name:58s} {p['training'] / 3600:7.2f} {p['MPC collection'] / 3600:8.2f} "
            f"{p['evaluation'] / 3600:7.2f} {p['total'] / 3600:8.2f}"
        )
    best_name, best = min(projections.items(), key=lambda item: item[1]["total"])
    print(f"fastest projection: {best['total'] / 60:.1f} min per run ({best_name})")
    print(f"peak resident memory of this process: {peak_gib:.2f} GiB")
    if card:
        print(f"peak GPU memory allocated: {gpu_peak_gib:.2f} GiB")

    validation = validate(paper, step_s, plan_s, ep_len) if args.validate else None

    suffix = "" if args.scale == "paper" else f"-{args.scale}"
    suffix += "" if device.type == "cpu" else f"-{device.type}"
    out = Path(args.out) / f"paper_run{suffix}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "family": "pendulum",
        "config": paper.to_dict(),
        "gradient_steps": grad_steps,
        "batched_mpc_steps": mpc_steps,
        "eval_envs": n_eval,
        "seconds_per_gradient_step": step_s,
        "seconds_per_batched_real_step": plan_s,
        "projected_seconds": projections,
        "peak_rss_gib": peak_gib,
        "device": card or "cpu",
        "gpu_peak_allocated_gib": gpu_peak_gib,
        "validation": validation,
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "machine": platform.machine(),
    }
    out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
