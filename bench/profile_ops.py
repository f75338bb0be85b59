"""Where the time goes: the top operators of a `ria` gradient step or of one CEM iteration.

Runs ``torch.profiler`` (operator level: it shows which tensor operations dominate, which a
Python-level sampler such as pyinstrument lumps into the calls that issue them) and prints
the top entries by self CPU time.

    python bench/profile_ops.py ria_step         # paper settings, exact ACDE, 10 steps
    python bench/profile_ops.py prediction_step  # the same model, prediction loss only
    python bench/profile_ops.py planning         # one CEM iteration, 10 envs, paper CEM
    python bench/profile_ops.py planning --precision bfloat16
"""

from __future__ import annotations

import argparse

import torch
from ria_step import PREDICTION_ONLY, make_stepper
from torch.profiler import profile

from ria_core import Config
from ria_core.method.data import TransitionDataset
from ria_core.method.factory import action_bounds, build_model, make_agent
from ria_core.method.methods import METHODS
from ria_core.method.rollout import RandomPolicy, collect


def profile_steps(method_name: str, steps: int) -> profile:
    paper = Config.for_scale("paper", env="pendulum", method="ria")
    low, high = action_bounds("pendulum")
    data = TransitionDataset(history_len=paper.model.history_len)
    data.add(collect("pendulum", "train", 20, RandomPolicy(low, high, seed=0), seed=0))
    method = PREDICTION_ONLY if method_name == "prediction_step" else METHODS["ria"]
    step, batches = make_stepper(paper, method, data, steps + 3)
    for b in batches[:3]:
        step(b)
    with profile() as prof:
        for b in batches[3:]:
            step(b)
    return prof


def profile_planning(precision: str) -> profile:
    paper = Config.for_scale("paper", env="pendulum", method="ria")
    paper = paper.replace(planner={"precision": precision})
    torch.manual_seed(0)
    agent = make_agent(build_model(paper).eval(), paper, seed=0)
    n, cem = 10, paper.planner.cem
    obs, z = torch.randn(n, 3), torch.randn(n, paper.model.z_dim)
    cand = torch.rand(n, cem.population, paper.planner.horizon, 1) * 4 - 2
    with torch.inference_mode():
        agent.score.returns(obs, z, cand)
        with profile() as prof:
            agent.score.returns(obs, z, cand)
    return prof


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("ria_step", "prediction_step", "planning"))
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--precision", default="float32")
    parser.add_argument("--rows", type=int, default=10)
    args = parser.parse_args()
    if args.what == "planning":
        prof = profile_planning(args.precision)
    else:
        prof = profile_steps(args.what, args.steps)
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.rows))


if __name__ == "__main__":
    main()
