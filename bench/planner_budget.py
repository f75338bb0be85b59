"""Oracle MPC return against the planner's cost on pendulum: how big a planner is enough.

The true physics of every setting (``TruePendulumModel``, one (mass, length) per environment,
all environments of a split planned in one batch) removes model error, so what is left is the
planner's. For each budget of a grid of horizons H, candidates P and CEM iterations I (elites
P // 4, the paper's 50 of 200; alpha, initial variance and sampling the paper's), it records:

* the oracle's returns, per setting and their mean per split: the training settings of a
  3 x 3 grid spanning the box (mass and length in {0.75, 1.0, 1.25},
  ``ria_core.analysis.contexts.grid_settings``) and every test setting, ``--episodes`` full
  episodes each, from fixed seeds, so every budget sees the same settings and start states
  (the seeds of ``evaluate_returns``: master seed 10,000, planner seed 10,000);
* the cost: CPU seconds per environment step on one thread (``time.thread_time``, which
  other jobs on a shared machine do not inflate as they do the wall clock, also recorded),
  for the oracle and for a learned model of the book preset's networks (``ria``: encoder
  256-128-64, 5 members of 4 x 200, z injected late; untrained, since the cost does not
  depend on the weights), ``--cost-envs`` test environments batched; and the model
  evaluations per environment step, H x P x I x E (E = 5), which those seconds follow.

Particles are not a knob here: with ``sample=False`` (the default, the reference code's) the
planner computes one particle per ensemble member, since the particles bound to one member
coincide, so ``particles`` changes neither the returns nor the cost (20 in every budget); they
would matter only for a stochastic model (``sample=True``). The oracle is deterministic.

bfloat16: the planner's ``precision="bfloat16"`` runs the model's matrix products under
autocast. The oracle has none (its physics is elementwise), so its returns do not change
(measured once here, and tests/test_oracle.py); for a learned model the script measures the
cost driver, the forward pass of the book-scale network on one step's rows and a planner
step, in float32 and bfloat16, and the effect of bfloat16 on what the planner decides, with a
book-scale ``ria`` model trained here (``train(Config.for_scale("book", method="ria"))``):
the candidates' model returns and the first planned action, in states of real test episodes.
Closed-loop returns of a learned model in bfloat16 are not measured: on a CPU without native
bfloat16 (``native_bfloat16_on_this_cpu`` in the JSON) it is emulated, and an evaluation of
every test setting would take hours.

Choice rule (``choose``): the cheapest budget, by model evaluations per environment step, whose
mean oracle return on the training settings and on the test settings are each at most
``--tolerance`` (3%) below the paper planner's (H 30, 200 candidates, 5 iterations); ties go
to the fewer measured seconds. The JSON also names the cheapest budget within tolerance on
each split alone (``cheapest_within_tolerance``): MPC collects in the training settings and is
evaluated in the test settings. Writes ``bench/results/planner_budget.json`` and
``planner_budget.png`` (return against cost, one point per budget and split).

    nice python bench/planner_budget.py           # the stored run (about 25 minutes, one
                                                  # niced thread beside other jobs)
    python bench/planner_budget.py --quick        # 3 budgets, 10-step episodes: checks the
                                                  # script (writes planner_budget-quick.json)
    python bench/planner_budget.py --replot       # no measuring: the rule applied again to
                                                  # the stored JSON, and its PNG redrawn
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np
import torch

from ria_core import Config, plot_planner_budget
from ria_core.analysis.contexts import grid_settings
from ria_core.envs import get_family
from ria_core.experiment.training import train
from ria_core.experiment.verify import processor
from ria_core.method.factory import build_model, make_agent
from ria_core.method.rollout import collect, history_window
from ria_core.planning import CEMConfig, CEMOptimizer, PlannerConfig, TruePendulumModel, model_agent

PAPER = (30, 200, 5)
"""The paper's planner: horizon, candidates, CEM iterations."""
BUDGETS = [
    PAPER,
    (30, 100, 5),
    (30, 100, 3),
    (30, 100, 2),
    (30, 50, 3),
    (40, 100, 3),
    (40, 50, 3),
    (25, 100, 3),
    (20, 200, 3),
    (20, 100, 3),
    (20, 50, 3),
    (15, 100, 3),
    (10, 100, 3),
]
"""The grid: horizons 10-40, 50-200 candidates, 2-5 iterations, around the paper's planner and
the (20, 100, 3) of the issue's timing; denser at horizons of 25 and more, since a first run
(horizons 10-30) found every shorter horizon far below the paper's on the training settings."""
QUICK_BUDGETS = [PAPER, (20, 100, 3), (10, 50, 2)]
SEED = 10_000
"""Master seed of the episodes and seed of the planner's draws (``evaluate_returns``'s)."""
PARTICLES = 20
"""Particles of every budget (the paper's; no effect with ``sample=False``, module docstring)."""


def planner(horizon: int, population: int, iterations: int, **kw) -> PlannerConfig:
    """One budget as a ``PlannerConfig``: elites P // 4, the paper's other CEM knobs."""
    cem = CEMConfig(population=population, elites=max(1, population // 4), iterations=iterations)
    return PlannerConfig(horizon=horizon, particles=PARTICLES, cem=cem, **kw)


def name_of(budget: tuple[int, int, int]) -> str:
    h, p, i = budget
    return f"H{h} P{p} I{i}"


def git_commit() -> str:
    """The checkout's commit, with ``+changes`` when the bench or the library differ from it."""
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "bench/planner_budget.py", "ria_core"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def oracle_run(split: str, ids: list[int], cfg: PlannerConfig, max_steps: int | None) -> dict:
    """Oracle MPC on the settings ``ids`` of ``split`` (one batch): returns and cost.

    The oracle scores all environments in one pass (``max_rows=None``): its physics is
    elementwise, so the cache-sized chunks that speed up a network's matrix products only add
    calls (about 2.7x the time at the paper's budget here), and the returns are the same."""
    cfg = dataclasses.replace(cfg, max_rows=None)
    spec = get_family("pendulum")
    settings = spec.settings(split)
    low, high = spec.action_bounds()
    model = TruePendulumModel(
        [settings[i]["mass"] for i in ids], [settings[i]["length"] for i in ids]
    )
    agent = model_agent(model, spec.reward_fn, low, high, cfg, seed=SEED)
    wall, cpu = time.perf_counter(), time.thread_time()
    trajs = collect("pendulum", split, len(ids), agent, seed=SEED, env_ids=ids, max_steps=max_steps)
    cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
    steps = sum(len(t) for t in trajs)
    rets = np.array([t.episode_return for t in trajs])
    per_setting = {str(i): float(rets[np.array(ids) == i].mean()) for i in sorted(set(ids))}
    return {
        "mean": float(rets.mean()),
        "std": float(rets.std()),
        "episodes": [float(r) for r in rets],
        "per_setting": per_setting,
        "cpu_s_per_env_step": cpu / steps,
        "wall_s_per_env_step": wall / steps,
        "trajectories": trajs,
    }


def model_step_cost(model, cfg: Config, ids: list[int], steps: int) -> dict:
    """CPU and wall seconds per environment step of MPC with ``model``, ``len(ids)`` test
    environments batched, ``steps`` real steps."""
    agent = make_agent(model, cfg, seed=0)
    wall, cpu = time.perf_counter(), time.thread_time()
    collect("pendulum", "test", len(ids), agent, seed=SEED, env_ids=ids, max_steps=steps)
    cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
    n = len(ids) * steps
    return {"cpu_s_per_env_step": cpu / n, "wall_s_per_env_step": wall / n}


def choose(rows: list[dict], tolerance: float, splits: tuple[str, ...] = ("train", "test")) -> dict:
    """The cheapest budget (model evaluations per env step, then measured model seconds) whose
    mean oracle return on each of ``splits`` is at most ``tolerance`` below the paper
    planner's, i.e. ``(R - R_paper) / |R_paper| >= -tolerance`` (the paper planner itself
    always qualifies). The rule of this bench takes both splits."""
    ok = [r for r in rows if all(r["change_vs_paper"][s] >= -tolerance for s in splits)]
    return min(ok, key=lambda r: (r["evaluations_per_env_step"], r["model_cpu_s_per_env_step"]))


def apply_rule(result: dict) -> dict:
    """Mark each budget of ``result`` within tolerance or not, and record the rule's choice
    (``chosen``) and, for comparison, the cheapest budget within tolerance on each split alone
    (``cheapest_within_tolerance``: the training settings are where MPC collects, the test
    settings where it is evaluated). Only the stored measurements are read."""
    rows, tol = result["budgets"], result["tolerance"]
    for row in rows:
        row["within_tolerance"] = all(c >= -tol for c in row["change_vs_paper"].values())
    best = choose(rows, tol)
    result["chosen"] = {
        "name": best["name"],
        "horizon": best["horizon"],
        "population": best["population"],
        "elites": best["elites"],
        "iterations": best["iterations"],
        "particles": best["particles"],
        "model_cost_vs_paper": best["model_cost_vs_paper"],
        "change_vs_paper": best["change_vs_paper"],
    }
    result["cheapest_within_tolerance"] = {
        "train and test (the rule)": best["name"],
        "train": choose(rows, tol, ("train",))["name"],
        "test": choose(rows, tol, ("test",))["name"],
    }
    return result


def paired_change(row: dict, paper: dict, split: str) -> tuple[float, float]:
    """Relative change of the mean return against the paper planner's, and the standard error
    of that change from the per-episode paired differences (same settings and start states)."""
    ref = paper["returns"][split]
    diff = np.array(row["returns"][split]["episodes"]) - np.array(ref["episodes"])
    scale = abs(ref["mean"])
    se = float(diff.std(ddof=1) / np.sqrt(len(diff))) if len(diff) > 1 else float("nan")
    return float(diff.mean() / scale), se / scale


def bfloat16_effects(
    chosen: PlannerConfig, trajs: list, quick: bool, cost_ids: list[int], n_states: int
) -> dict:
    """What bfloat16 planning does to a learned book-scale model on this machine (module
    docstring): forward-pass and planner-step cost, candidate returns, first actions."""
    spec = get_family("pendulum")
    out: dict = {}
    # -- cost of the forward pass on one model step's rows, untrained book-scale model
    book = Config.for_scale("book", method="ria")
    torch.manual_seed(0)
    net = build_model(book).eval()
    n_members = book.model.ensemble_size
    rows = len(cost_ids) * chosen.cem.population
    gen = torch.Generator().manual_seed(0)
    obs = torch.randn(n_members, rows, spec.obs_dim, generator=gen)
    act = torch.rand(n_members, rows, spec.act_dim, generator=gen) * 4 - 2
    z = torch.randn(n_members, rows, book.model.z_dim, generator=gen)
    forward = {}
    for precision in ("float32", "bfloat16"):
        times = []
        for _ in range(2 if quick else 5):
            cpu = time.thread_time()
            bf16 = precision == "bfloat16"
            with torch.inference_mode(), torch.autocast("cpu", torch.bfloat16, enabled=bf16):
                net.predict_next_obs(obs, act, z)
            times.append(time.thread_time() - cpu)
        forward[precision] = min(times[1:]) if len(times) > 1 else times[0]
    out["forward_pass"] = {
        "rows": [n_members, rows],
        "cpu_s": forward,
        "bfloat16_over_float32": forward["bfloat16"] / forward["float32"],
        "note": "one predict_next_obs of the untrained book-scale ria model on one planning "
        "step's rows (E x envs x candidates of the chosen budget), best of a few, one thread",
    }
    print(
        f"forward pass on {n_members} x {rows} rows: float32 {forward['float32']:.4f} s, "
        f"bfloat16 {forward['bfloat16']:.4f} s CPU",
        flush=True,
    )
    # -- a trained book-scale ria model: candidate returns and first actions, both precisions
    t0 = time.perf_counter()
    train_cfg = Config.for_scale("smoke" if quick else "book", method="ria", seed=0)
    model = train(train_cfg, progress=False).model.eval()
    out["trained_model"] = {
        "config": f"Config.for_scale({train_cfg.scale!r}, method='ria', seed=0)",
        "train_seconds": time.perf_counter() - t0,
    }
    print(
        f"trained the {train_cfg.scale} ria model in {time.perf_counter() - t0:.0f} s", flush=True
    )
    torch.set_num_threads(1)  # whatever training set
    with torch.inference_mode():
        out.update(bfloat16_decisions(model, train_cfg, chosen, trajs, n_states))
    return out


def bfloat16_decisions(
    model, train_cfg: Config, chosen: PlannerConfig, trajs: list, n_states: int
) -> dict:
    """Candidate returns and first planned actions of ``model`` in float32 and bfloat16, in
    states of the real episodes ``trajs``, and the planner step's cost in both."""
    spec = get_family("pendulum")
    out: dict = {}
    k = train_cfg.model.history_len
    # States of real test episodes (the oracle's, at the chosen budget), with their histories.
    picks = [(j, t) for j in range(len(trajs)) for t in (50, 120) if t < len(trajs[j])]
    picks = picks[:n_states] if picks else [(j, 0) for j in range(min(n_states, len(trajs)))]
    s_obs = np.stack([trajs[j].obs[t] for j, t in picks])
    s_hist = np.stack(
        [history_window(trajs[j].obs, trajs[j].act, trajs[j].next_obs, t, k) for j, t in picks]
    )
    planner_cfg = {p: dataclasses.replace(chosen, precision=p) for p in ("float32", "bfloat16")}
    agents = {
        p: make_agent(model, train_cfg.replace(planner=cfg), seed=0)
        for p, cfg in planner_cfg.items()
    }
    obs_t = torch.as_tensor(s_obs)
    z_t = model.planning_context(torch.as_tensor(s_hist))
    # The first CEM population of each state: around the middle, with the initial variance,
    # drawn by an optimiser of its own (the agents' generators stay untouched for act below).
    low, high = agents["float32"].optimizer.lower, agents["float32"].optimizer.upper
    opt = CEMOptimizer(chosen.cem, low, high, torch.Generator().manual_seed(1))
    mean = opt.middle.expand(len(picks), -1, -1)
    cand = opt._sample(mean, (opt.cfg.init_var * opt._half_range_sq).expand_as(mean))
    ret = {p: agents[p]._returns(obs_t, z_t, cand) for p in agents}
    ref, low = ret["float32"], ret["bfloat16"]
    rel = ((low - ref).abs() / ref.abs().clamp_min(1e-6)).flatten()
    n_elite = chosen.cem.elites
    overlap = [
        len(set(ref[i].topk(n_elite).indices.tolist()) & set(low[i].topk(n_elite).indices.tolist()))
        / n_elite
        for i in range(len(ref))
    ]
    out["candidate_returns"] = {
        "states": len(picks),
        "candidates_per_state": int(cand.shape[1]),
        "median_relative_difference": float(rel.median()),
        "max_relative_difference": float(rel.max()),
        "mean_elite_overlap": float(np.mean(overlap)),
        "min_elite_overlap": float(np.min(overlap)),
        "note": "model returns over the chosen horizon of the first CEM population (drawn "
        "around the middle of the bounds), float32 vs bfloat16 matrix products",
    }
    # First planned action in both precisions (same planner seed, same states), and its cost.
    actions, step_cost = {}, {}
    for p, agent in agents.items():
        agent.reset(len(picks))
        cpu = time.thread_time()
        actions[p] = agent.act(s_obs, s_hist)
        step_cost[p] = (time.thread_time() - cpu) / len(picks)
    du = np.abs(actions["bfloat16"] - actions["float32"]).ravel()
    out["first_action"] = {
        "states": len(picks),
        "mean_abs_difference": float(du.mean()),
        "max_abs_difference": float(du.max()),
        "action_range": [float(x) for x in spec.action_bounds()[0]]
        + [float(x) for x in spec.action_bounds()[1]],
        "planner_cpu_s_per_env_step": step_cost,
        "bfloat16_over_float32": step_cost["bfloat16"] / step_cost["float32"],
    }
    print(
        f"bfloat16 vs float32, trained model: candidate returns differ by median "
        f"{float(rel.median()):.2e} (max {float(rel.max()):.2e}), elite overlap "
        f"{np.mean(overlap):.2f}; first actions by {du.mean():.3f} on average (max "
        f"{du.max():.3f}); planner step {step_cost['bfloat16']:.2f} s vs "
        f"{step_cost['float32']:.2f} s CPU per env step",
        flush=True,
    )
    return out


def save_figure(result: dict, path: Path) -> None:
    """The figure of ``result`` (``plot_planner_budget``), saved as ``path``."""
    fig = plot_planner_budget(result, title="pendulum, true-physics MPC: return against cost")
    fig.savefig(path, dpi=130)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per setting")
    parser.add_argument("--max-steps", type=int, default=None, help="cut episodes (quick)")
    parser.add_argument("--tolerance", type=float, default=0.03)
    parser.add_argument("--cost-envs", type=int, default=16, help="envs batched for the cost")
    parser.add_argument("--cost-steps", type=int, default=1, help="real steps timed per budget")
    parser.add_argument("--bf16-states", type=int, default=8)
    parser.add_argument("--quick", action="store_true", help="3 budgets, 10-step episodes")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    parser.add_argument(
        "--replot",
        action="store_true",
        help="measure nothing: apply the choice rule to the stored JSON's measurements again, "
        "rewrite its choice fields and redraw the PNG",
    )
    args = parser.parse_args()
    if args.replot:
        stem = Path(args.out) / ("planner_budget" + ("-quick" if args.quick else ""))
        result = apply_rule(json.loads(stem.with_suffix(".json").read_text()))
        stem.with_suffix(".json").write_text(json.dumps(result, indent=2) + "\n")
        save_figure(result, stem.with_suffix(".png"))
        print(f"chosen: {result['chosen']['name']}; {result['cheapest_within_tolerance']}")
        return
    torch.set_num_threads(1)
    budgets = QUICK_BUDGETS if args.quick else BUDGETS
    if args.quick:
        args.max_steps, args.episodes, args.cost_steps, args.bf16_states = 10, 1, 1, 4
    spec = get_family("pendulum")
    train_grid = grid_settings("pendulum", 3)
    test_all = list(range(len(spec.settings("test"))))
    if args.quick:
        train_grid, test_all = train_grid[::4], test_all[::5]
    splits = {"train": train_grid, "test": test_all}
    env_ids = {s: [i for i in ids for _ in range(args.episodes)] for s, ids in splits.items()}
    cost_ids = test_all[: args.cost_envs] if not args.quick else test_all
    cost_ids = (cost_ids * args.cost_envs)[: args.cost_envs]
    book = Config.for_scale("book", method="ria")
    torch.manual_seed(0)
    cost_model = build_model(book).eval()
    n_members = book.model.ensemble_size
    started = time.perf_counter()
    # Warm-up: the first planner calls allocate buffers and pick kernels.
    model_step_cost(cost_model, book.replace(planner=planner(5, 20, 1)), cost_ids[:2], 1)
    print(
        f"pendulum: {len(train_grid)} training settings {train_grid}, {len(test_all)} test "
        f"settings, {args.episodes} episode(s) each, {len(budgets)} budgets; "
        f"processor {processor()}, torch {torch.__version__}, 1 thread",
        flush=True,
    )
    rows = []
    keep_trajs = {}
    for b in budgets:
        cfg = planner(*b)
        row = {
            "name": name_of(b),
            "horizon": b[0],
            "population": b[1],
            "elites": cfg.cem.elites,
            "iterations": b[2],
            "particles": PARTICLES,
            "evaluations_per_env_step": b[0] * b[1] * b[2] * n_members,
            "returns": {},
        }
        cpu_oracle, steps_oracle = 0.0, 0
        for split, ids in env_ids.items():
            res = oracle_run(split, ids, cfg, args.max_steps)
            keep_trajs[(row["name"], split)] = res.pop("trajectories")
            row["returns"][split] = res
            n = len(ids) * (args.max_steps or spec.episode_length)
            cpu_oracle += res["cpu_s_per_env_step"] * n
            steps_oracle += n
        row["oracle_cpu_s_per_env_step"] = cpu_oracle / steps_oracle
        cost = model_step_cost(cost_model, book.replace(planner=cfg), cost_ids, args.cost_steps)
        row["model_cpu_s_per_env_step"] = cost["cpu_s_per_env_step"]
        row["model_wall_s_per_env_step"] = cost["wall_s_per_env_step"]
        rows.append(row)
        print(
            f"[{time.perf_counter() - started:6.0f} s] {row['name']:<13} train "
            f"{row['returns']['train']['mean']:8.1f}  test {row['returns']['test']['mean']:8.1f}"
            f"  | oracle {row['oracle_cpu_s_per_env_step']:.4f} s, model "
            f"{row['model_cpu_s_per_env_step']:.3f} s CPU per env step",
            flush=True,
        )
    paper = rows[0]
    for row in rows:
        row["ratio_to_paper"], row["change_vs_paper"], row["change_se"] = {}, {}, {}
        for split in splits:
            row["ratio_to_paper"][split] = (
                row["returns"][split]["mean"] / paper["returns"][split]["mean"]
            )
            change, se = paired_change(row, paper, split)
            row["change_vs_paper"][split], row["change_se"][split] = change, se
        row["model_cost_vs_paper"] = (
            row["model_cpu_s_per_env_step"] / paper["model_cpu_s_per_env_step"]
        )
    chosen_name = apply_rule({"budgets": rows, "tolerance": args.tolerance})["chosen"]["name"]
    best = next(r for r in rows if r["name"] == chosen_name)
    chosen_cfg = planner(best["horizon"], best["population"], best["iterations"])
    print(f"chosen: {best['name']} ({best['model_cost_vs_paper']:.2f} x the paper's cost)")

    # bfloat16 with the oracle: the same budget in both precisions (the oracle has no matmul).
    bf16_oracle = oracle_run(
        "test",
        env_ids["test"],
        dataclasses.replace(chosen_cfg, precision="bfloat16"),
        args.max_steps,
    )
    bf16_oracle.pop("trajectories")
    ref_eps = np.array(best["returns"]["test"]["episodes"])
    bfloat16 = {
        "oracle": {
            "budget": best["name"],
            "split": "test",
            "mean_float32": best["returns"]["test"]["mean"],
            "mean_bfloat16": bf16_oracle["mean"],
            "max_abs_episode_difference": float(
                np.abs(np.array(bf16_oracle["episodes"]) - ref_eps).max()
            ),
            "note": "autocast changes matrix products only; the oracle's physics is "
            "elementwise, so bfloat16 leaves its plans and returns unchanged",
        }
    }
    print(f"oracle, bfloat16 vs float32 at {best['name']}: {bfloat16['oracle']}", flush=True)
    bfloat16.update(
        bfloat16_effects(
            chosen_cfg, keep_trajs[(best["name"], "test")], args.quick, cost_ids, args.bf16_states
        )
    )
    native = any(
        getattr(torch.cpu, f, lambda: False)()
        for f in ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    )
    bfloat16["native_bfloat16_on_this_cpu"] = bool(native)

    result = {
        "script": "bench/planner_budget.py",
        "command": "nice python bench/planner_budget.py" + (" --quick" if args.quick else ""),
        "date": datetime.date.today().isoformat(),
        "processor": processor(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "commit": git_commit(),
        "family": "pendulum",
        "settings": {
            split: [{"id": i, **spec.settings(split)[i]} for i in ids]
            for split, ids in splits.items()
        },
        "train_settings_rule": "grid_settings('pendulum', 3): mass and length in "
        "{0.75, 1.0, 1.25}, all 9 combinations",
        "episodes_per_setting": args.episodes,
        "steps_per_episode": args.max_steps or spec.episode_length,
        "seeds": {"collect_master_seed": SEED, "planner_seed": SEED},
        "planner_common": {
            "elites": "population // 4",
            "particles": PARTICLES,
            "alpha": chosen_cfg.cem.alpha,
            "init_var": chosen_cfg.cem.init_var,
            "sampling": chosen_cfg.cem.sampling,
            "sample": chosen_cfg.sample,
            "propagation": chosen_cfg.propagation,
            "precision": chosen_cfg.precision,
        },
        "particles_note": "sample=False: one particle per ensemble member is computed whatever "
        "'particles' says, so it changes neither returns nor cost; the oracle is deterministic",
        "cost_model": {
            "config": "Config.for_scale('book', method='ria'), untrained",
            "ensemble_size": n_members,
            "envs_batched": len(cost_ids),
            "steps_timed": args.cost_steps,
            "clock": "time.thread_time of the one torch thread",
        },
        "tolerance": args.tolerance,
        "rule": "the cheapest budget (model evaluations per env step, then measured seconds) "
        "whose mean train and test oracle returns are each at most tolerance below the paper "
        "planner's: (R - R_paper) / |R_paper| >= -tolerance",
        "paper_budget": name_of(PAPER),
        "budgets": rows,
        "bfloat16": bfloat16,
        "seconds": time.perf_counter() - started,
    }
    apply_rule(result)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "planner_budget" + ("-quick" if args.quick else "")
    (out / f"{stem}.json").write_text(json.dumps(result, indent=2) + "\n")
    save_figure(result, out / f"{stem}.png")

    print(
        f"\n{'budget':<13}{'evals':>9}{'model s':>9}{'x paper':>8}{'train':>9}{'test':>9}"
        f"{'d train':>9}{'d test':>9}"
    )
    for r in rows:
        print(
            f"{r['name']:<13}{r['evaluations_per_env_step']:>9}"
            f"{r['model_cpu_s_per_env_step']:>9.3f}{r['model_cost_vs_paper']:>8.2f}"
            f"{r['returns']['train']['mean']:>9.1f}{r['returns']['test']['mean']:>9.1f}"
            f"{r['change_vs_paper']['train']:>9.1%}{r['change_vs_paper']['test']:>9.1%}"
            + ("  *" if r is best else "")
        )
    print(f"wrote {out / stem}.json and .png in {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
