"""Batched vs one-environment-at-a-time CEM-MPC collection, at the paper's planner settings.

The real ``ria`` model of the paper preset (untrained: planning costs the same whatever the
weights; a context encoder 256-128-64 -> z of 10, an ensemble of 5 Gaussian MLPs with 4 hidden
layers of 200 swish units, z injected late) plans 10 pendulum episodes with horizon 30, 200
candidates, 50 elites, 5 iterations and 20 particles (one computed per member: the planner uses
the means). Prints real environment steps per second for both ways, in float32 and in bfloat16,
and their ratios, and writes them to ``bench/results/planning_batched.json``.

    python bench/planning_batched.py --steps 3 --repeats 2   # shortened episodes (quick)
    python bench/planning_batched.py --device cuda    # full episodes on a GPU (writes
                                                      # planning_batched-cuda.json)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch
from ria_step import synchronize

from ria_core import Config
from ria_core.envs import get_family
from ria_core.method.factory import build_model, make_agent
from ria_core.method.rollout import collect


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--steps", type=int, default=None, help="cut episodes (default: full)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--precision", default="float32,bfloat16", help="comma-separated")
    parser.add_argument("--repeats", type=int, default=1, help="alternating runs; best is kept")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()

    spec = get_family("pendulum")
    torch.manual_seed(0)
    # The planner makes its tensors on the config's device, so the config must name the model's.
    config = Config.for_scale("paper", env="pendulum", method="ria", device=args.device)
    model = build_model(config).to(args.device).eval()
    steps = spec.episode_length if args.steps is None else min(args.steps, spec.episode_length)
    env_steps = args.episodes * steps
    modes = [
        (f"{layout}, {precision}", batch_size, {"precision": precision})
        for precision in args.precision.split(",")
        for layout, batch_size in (("batched", None), ("one at a time", 1))
    ]
    # The batched float32 case once more in a single model pass (no max_rows chunks).
    modes.append(("batched, float32, one pass", None, {"precision": "float32", "max_rows": None}))
    times: dict[str, list[float]] = {name: [] for name, _, _ in modes}
    # Alternate the modes and keep each one's best time: on a shared CPU, other load only ever
    # slows a run down, so the minimum is the least disturbed estimate.
    for _ in range(args.repeats):
        for name, batch_size, planner in modes:
            cfg = config.replace(planner=planner)
            agent = make_agent(model, cfg, seed=0)
            # Warm-up: first calls allocate buffers and pick kernels.
            collect("pendulum", "train", 1, agent, seed=0, max_steps=1)
            synchronize(args.device)
            start = time.perf_counter()
            collect(
                "pendulum",
                "train",
                args.episodes,
                agent,
                seed=0,
                batch_size=batch_size,
                max_steps=steps,
            )
            synchronize(args.device)
            times[name].append(time.perf_counter() - start)
    rows = [
        {
            "mode": name,
            "seconds": min(times[name]),
            "env_steps_per_s": env_steps / min(times[name]),
            "seconds_per_env_step": min(times[name]) / env_steps,
            "all_seconds": times[name],
        }
        for name, _, _ in modes
    ]
    base = rows[1]["env_steps_per_s"]  # one at a time, first precision
    ratios = {row["mode"]: row["env_steps_per_s"] / base for row in rows}

    device_name = (
        torch.cuda.get_device_name(args.device) if args.device.startswith("cuda") else "cpu"
    )
    pc = config.planner
    print(
        f"pendulum, {args.episodes} episodes x {steps} steps, H={pc.horizon} "
        f"P={pc.cem.population} I={pc.cem.iterations} K={pc.cem.elites} R={pc.particles}, "
        f"E={config.model.ensemble_size}"
    )
    print(f"device: {device_name}, torch threads: {torch.get_num_threads()}")
    print(f"{'mode':<26}{'seconds':>10}{'env steps/s':>14}{'x base':>9}   (best of {args.repeats})")
    for row in rows:
        print(
            f"{row['mode']:<26}{row['seconds']:>10.2f}{row['env_steps_per_s']:>14.3f}"
            f"{ratios[row['mode']]:>9.2f}"
        )
    print(f"base: {rows[1]['mode']}")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {
        "family": "pendulum",
        "episodes": args.episodes,
        "steps_per_episode": steps,
        "full_episode_length": spec.episode_length,
        "planner": config.to_dict()["planner"],
        "model": config.to_dict()["model"],
        "device": device_name,
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "repeats": args.repeats,
        "results": rows,
        "speedup_over_one_at_a_time_float32": ratios,
    }
    suffix = "" if args.device == "cpu" else f"-{args.device.split(':')[0]}"
    (out / f"planning_batched{suffix}.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
