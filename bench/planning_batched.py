"""Batched vs one-environment-at-a-time CEM-MPC collection, at the paper's planner settings.

A stand-in for the learned model (random weights, the real model's sizes: a context encoder
256-128-64 -> z of 10 on the last 10 transitions, and an ensemble of 5 Gaussian MLPs with 4 hidden
layers of 200 swish units) plans 10 pendulum episodes with horizon 30, 200 candidates, 50 elites,
5 iterations and 20 particles. Prints real environment steps per second for both ways and their
ratio, and writes them to ``bench/results/planning_batched.json``.

    python bench/planning_batched.py --steps 5        # shortened episodes (quick)
    python bench/planning_batched.py --device cuda    # full episodes on a GPU
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from ria_core.envs import get_family
from ria_core.planning import CEMConfig, MPCAgent, PlannerConfig
from ria_core.rollout import collect


class StandInEnsemble(nn.Module):
    """Random-weight model with the real one's sizes; implements ``PlanningModel``."""

    def __init__(
        self, ds: int, da: int, k: int = 10, dz: int = 10, members: int = 5, hidden: int = 200
    ) -> None:
        super().__init__()
        self.ensemble_size = members
        self.encoder = nn.Sequential(
            nn.Flatten(),
            nn.Linear(k * (2 * ds + da), 256),
            nn.ReLU(),
            nn.Linear(256, 128),
            nn.ReLU(),
            nn.Linear(128, 64),
            nn.ReLU(),
            nn.Linear(64, dz),
        )
        sizes = [ds + da + dz, hidden, hidden, hidden, hidden, 2 * ds]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.randn(members, i, o) / i**0.5)
            for i, o in zip(sizes[:-1], sizes[1:], strict=True)
        )
        self.biases = nn.ParameterList(nn.Parameter(torch.zeros(members, 1, o)) for o in sizes[1:])

    def encode(self, history: Tensor) -> Tensor:
        """``[n, k, 2ds+da] -> z [n, dz]``."""
        return self.encoder(history)

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Tensor | None, sample: bool = False
    ) -> Tensor:
        """``[E, M, ds], [E, M, da], [E, M, dz] -> [E, M, ds]`` (obs + predicted difference)."""
        x = torch.cat([obs, act, z], dim=-1)
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(b, x, w)
            if i < len(self.weights) - 1:
                x = nn.functional.silu(x)
        mean, logvar = x.chunk(2, dim=-1)
        if sample:
            mean = mean + torch.randn_like(mean) * (0.5 * logvar).exp()
        return obs + 0.01 * torch.tanh(mean)  # small steps keep the stand-in's rollouts bounded


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--steps", type=int, default=None, help="cut episodes (default: full)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--repeats", type=int, default=1, help="alternating runs; best is kept")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()

    spec = get_family("pendulum")
    torch.manual_seed(0)
    model = StandInEnsemble(spec.obs_dim, spec.act_dim).to(args.device).eval()
    cfg = PlannerConfig(
        horizon=30,
        cem=CEMConfig(population=200, elites=50, iterations=5, alpha=0.1, init_var=0.25),
        particles=20,
        propagation="ts_inf",
    )
    low, high = np.full(spec.act_dim, -2.0), np.full(spec.act_dim, 2.0)
    steps = spec.episode_length if args.steps is None else min(args.steps, spec.episode_length)
    env_steps = args.episodes * steps
    modes = (("batched", None), ("one at a time", 1))
    times: dict[str, list[float]] = {name: [] for name, _ in modes}
    # Alternate the modes and keep each one's best time: on a shared CPU, other load only ever
    # slows a run down, so the minimum is the least disturbed estimate.
    for _ in range(args.repeats):
        for name, batch_size in modes:
            agent = MPCAgent(model, spec.reward_fn, low, high, cfg, seed=0, device=args.device)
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
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            times[name].append(time.perf_counter() - start)
    rows = [
        {
            "mode": name,
            "seconds": min(times[name]),
            "env_steps_per_s": env_steps / min(times[name]),
            "all_seconds": times[name],
        }
        for name, _ in modes
    ]
    ratio = rows[0]["env_steps_per_s"] / rows[1]["env_steps_per_s"]

    device_name = (
        torch.cuda.get_device_name(args.device) if args.device.startswith("cuda") else "cpu"
    )
    print(f"pendulum, {args.episodes} episodes x {steps} steps, H=30 P=200 I=5 K=50 R=20, E=5")
    print(f"device: {device_name}, torch threads: {torch.get_num_threads()}")
    print(f"{'mode':<15}{'seconds':>10}{'env steps/s':>14}   (best of {args.repeats})")
    for row in rows:
        print(f"{row['mode']:<15}{row['seconds']:>10.2f}{row['env_steps_per_s']:>14.3f}")
    print(f"batched / one at a time: {ratio:.2f}x")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {
        "family": "pendulum",
        "episodes": args.episodes,
        "steps_per_episode": steps,
        "full_episode_length": spec.episode_length,
        "planner": {
            "horizon": 30,
            "population": 200,
            "iterations": 5,
            "elites": 50,
            "particles": 20,
            "ensemble_size": 5,
            "hidden": [200] * 4,
        },
        "device": device_name,
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "repeats": args.repeats,
        "results": rows,
        "ratio_batched_over_single": ratio,
    }
    (out / "planning_batched.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
