# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---


# %% [markdown]
# # Research record: how the planning protocol was fixed
#
# Chapter 6 plans with CEM and MPC; chapter 8 compares the methods' returns from the stored
# `returns` runs. This page records how that protocol was chosen, from measurements made
# before its runs: what a planner step costs, how big a planner the pendulum needs (a rule
# over 13 budgets), how many iterations of Algorithm 1 a fair return needs (a pilot), and what
# a run costs. It is for researchers who want to check the choices; a student can skip it.

# %% tags=["hide-input"]
# %matplotlib inline
import json
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from IPython.display import display

from ria_core import (
    PLATEAU_TOLERANCE,
    TEST_RETURNS,
    Config,
    iterations_to_plateau,
    load_results,
    load_return_curves,
    load_setting_returns,
    planned_curve_points,
    plot_planner_budget,
    plot_return_curves,
    projected_run_seconds,
    read_iterations,
    read_metrics,
    run_dir_for,
)

# %% [markdown]
# ## What a real step costs at the paper's scale
#
# With the paper's planner, one real step of one environment is $30 \times 5$ model steps on
# $5 \times 200$ rows: 150,000 evaluations of a 4 × 200 network, about $4 \cdot 10^{10}$
# floating-point operations. That arithmetic, not Python overhead, is what a CPU spends its
# time on, so planning many environments in one batch helps far less on a CPU than on a GPU.
# Two knobs of `PlannerConfig` matter here. `precision="bfloat16"` runs the model's matrix
# products in bfloat16: fast on CPUs with AMX or AVX512-BF16 and on GPUs, and candidate
# returns changed by about 0.3% on a random paper-sized model (`tests/test_planning.py`).
# `max_rows` splits large batches into cache-sized passes in float32. The stored benchmark
# below was measured by `python bench/planning_batched.py --steps 3 --repeats 2`
# (`bench/README.md` names the machine); it is read from its JSON file, not recomputed here.

# %%
bench_file = Path("..") / "bench" / "results" / "planning_batched.json"
if bench_file.exists():
    bench = json.loads(bench_file.read_text())
    print(
        f"device: {bench['device']}, {bench['torch_threads']} torch threads, torch {bench['torch']}"
    )
    display(
        pd.DataFrame(bench["results"])
        .set_index("mode")[["seconds_per_env_step", "env_steps_per_s"]]
        .assign(speedup=pd.Series(bench["speedup_over_one_at_a_time_float32"]))
        .round(3)
    )
else:
    print(f"no stored benchmark at {bench_file}")

# %% tags=["remove-cell"]
# On the stored (CPU) benchmark, batching the environments gains little in float32.
if bench_file.exists() and bench["device"] == "cpu":
    assert bench["speedup_over_one_at_a_time_float32"]["batched, float32"] < 2.0


# %% [markdown]
# ## How big a planner?
#
# The paper's planner ($H = 30$, 200 candidates, 5 CEM iterations) costs about a second of CPU
# per real step of every environment, with a learned model of this book's size. A protocol
# that collects its data with MPC and evaluates every test setting pays that at every step.
# How much of it does the pendulum need? With the true physics, a budget's return measures the
# planner alone. `bench/planner_budget.py` ran the true-physics planner on a 3 × 3 grid of
# training settings (mass and length in {0.75, 1.0, 1.25}) and on all 16 test settings, four
# episodes each from fixed seeds (the same start states for every budget). It tried 13 budgets
# $(H, n_{\mathrm{cand}}, \text{iterations})$, elites a quarter of the candidates, and timed
# each planning 16 environments with a learned model of the book's networks, on one thread.
# We read the JSON it wrote (`bench/results/planner_budget.json`; `bench/README.md` names the
# machine). The changes are against the paper planner's mean return,
# $(R - R_{\mathrm{paper}}) / |R_{\mathrm{paper}}|$, with the standard error of the paired
# per-episode differences.

# %%
budget_file = Path("..") / "bench" / "results" / "planner_budget.json"
budget = json.loads(budget_file.read_text())
budget_rows = {b["name"]: b for b in budget["budgets"]}
# A budget's change against the paper planner on a split, with its standard error.
change_text = lambda b, split: (  # noqa: E731
    f"{b['change_vs_paper'][split]:+.1%} ± {b['change_se'][split]:.1%}"
)
print(
    f"{budget['processor']}, torch {budget['torch']}, {budget['torch_threads']} thread, "
    f"{budget['date']}; {budget['episodes_per_setting']} episodes per setting"
)
display(
    pd.DataFrame(
        {
            "H/cand/iter": f"{b['horizon']}/{b['population']}/{b['iterations']}",
            "s per step (model)": round(b["model_cpu_s_per_env_step"], 3),
            "x paper (seconds)": round(b["model_cost_vs_paper"], 2),
            "train return": round(b["returns"]["train"]["mean"], 1),
            "test return": round(b["returns"]["test"]["mean"], 1),
            "train change": change_text(b, "train"),
            "test change": change_text(b, "test"),
        }
        for b in budget["budgets"]
    ).set_index("H/cand/iter")
)

# %% mystnb={"figure": {"caption": "True-physics MPC on the pendulum: the return of each planner budget against its cost, on the training and on the test settings, relative to the paper planner.", "name": "fig-planner-budget"}, "image": {"alt": "Scatter plots of the return change against the paper planner for 13 planner budgets, against their cost per real step, for the training settings and the test settings; budgets are labelled by horizon, candidates and iterations."}}
fig = plot_planner_budget(budget, title="true-physics MPC on pendulum: return against cost")
plt.show()

# %%
print("the rule:", budget["rule"], f"(tolerance {budget['tolerance']:.0%})")
print("cheapest within tolerance:", budget["cheapest_within_tolerance"])

# %% tags=["remove-cell"]
_paper_b = budget_rows[budget["paper_budget"]]
_ch = {n: b["change_vs_paper"] for n, b in budget_rows.items()}
_se = {n: b["change_se"] for n, b in budget_rows.items()}
_h = {n: b["horizon"] for n, b in budget_rows.items()}
assert (_paper_b["horizon"], _paper_b["population"], _paper_b["iterations"]) == (30, 200, 5)
assert len(budget_rows) == 13 and budget["episodes_per_setting"] == 4
assert len(budget["settings"]["train"]) == 9 and len(budget["settings"]["test"]) == 16
assert {s["mass"] for s in budget["settings"]["train"]} == {0.75, 1.0, 1.25}
assert {s["length"] for s in budget["settings"]["train"]} == {0.75, 1.0, 1.25}
# "about a second of CPU per real step" for the paper planner, learned book-sized model
assert 0.7 < _paper_b["model_cpu_s_per_env_step"] < 1.3, _paper_b["model_cpu_s_per_env_step"]
assert budget["cost_model"]["envs_batched"] == 16 and budget["torch_threads"] == 1


# %% [markdown]
# What the table and the figure show:
#
# - **The horizon is the knob that matters.** Every horizon under 30 loses more than 10% of the
#   paper planner's return on the training settings, and no number of candidates makes up for
#   it: at $H = 20$, 200 candidates do no better than 50. At $H = 30$ or 40 every budget of the
#   grid stays within 3% of the paper's there, down to 50 candidates and 3 iterations at about a
#   fifth of its cost.
# - **The test settings ask for more.** There every budget but the paper's own loses more than
#   8%, and a longer horizon loses more than a third. With four episodes per setting the
#   standard errors are a few percent: the loss of 100 candidates with 5 iterations at $H = 30$
#   is within 1.5 of them, the other budgets at $H = 30$ lie 2.5 or more below.
# - **So by the rule, within 3% on both splits, the choice is the paper planner itself**: no
#   cheaper budget of the grid qualifies. The cheapest budget within 3% on the training
#   settings alone, where MPC collects its data, is $H = 30$ with 50 candidates and 3
#   iterations. It is the planner of the `returns` preset (`Config.for_scale("returns")`),
#   which accepts its loss on the test settings (the table's "test change" of H30 P50 I3) for
#   a fifth of the cost.
# - **The seconds are one timed step per budget.** They follow the model evaluations per step
#   ($H \times n_{\mathrm{cand}} \times$ iterations $\times E$) except at 30/50/3: it reads the
#   same seconds as 40/50/3 and 20/100/3, which make a third more evaluations (30,000 against
#   22,500) and agree with each other. One timed step is a noisy clock; the rule orders budgets
#   by evaluations and uses the seconds only to break ties, so the choice does not depend on
#   it. By evaluations, 30/50/3 costs 15% of the paper planner.
#
# Why the test settings resist a cheap planner shows per setting: no single horizon suits them
# all.

# %%
_cols = {"20/100/3": "H20 P100 I3", "30/200/5 (paper)": "H30 P200 I5"}
_cols.update({"30/50/3": "H30 P50 I3", "40/100/3": "H40 P100 I3"})
per_setting_budget = pd.DataFrame(
    {
        "mass": [s["mass"] for s in budget["settings"]["test"]],
        "length": [s["length"] for s in budget["settings"]["test"]],
        **{
            label: [
                round(budget_rows[name]["returns"]["test"]["per_setting"][str(s["id"])])
                for s in budget["settings"]["test"]
            ]
            for label, name in _cols.items()
        },
    },
    index=pd.Index([s["id"] for s in budget["settings"]["test"]], name="test setting"),
)
display(per_setting_budget)
returns_planner = Config.for_scale("returns").planner
print("returns preset's planner:", returns_planner)

# %% tags=["remove-cell"]
# "Every horizon under 30 loses more than 10% on the training settings"
assert all(_ch[n]["train"] < -0.10 for n in _ch if _h[n] < 30), _ch
# "at H = 20, 200 candidates do no better than 50"
assert _ch["H20 P200 I3"]["train"] <= _ch["H20 P50 I3"]["train"]
# "At H = 30 or 40 every budget stays within 3% there"
assert all(_ch[n]["train"] >= -0.03 for n in _ch if _h[n] >= 30), _ch
# "down to 50 candidates and 3 iterations at about a fifth of its cost"
assert 0.15 < budget_rows["H30 P50 I3"]["model_cost_vs_paper"] < 0.25
# "every budget but the paper's loses more than 8% on the test settings"
assert all(_ch[n]["test"] < -0.08 for n in _ch if n != "H30 P200 I5"), _ch
# "a longer horizon loses more than a third"
assert all(_ch[n]["test"] < -1 / 3 for n in _ch if _h[n] > 30), _ch
# "standard errors of a few percent; 100/5 within 1.5 of them, the other H 30 budgets 2.5+"
assert all(0.01 < _se[n]["test"] < 0.07 for n in _ch if _h[n] == 30 and n != "H30 P200 I5")
assert -_ch["H30 P100 I5"]["test"] < 1.5 * _se["H30 P100 I5"]["test"]
for _n in ("H30 P100 I3", "H30 P100 I2", "H30 P50 I3"):
    assert -_ch[_n]["test"] > 2.5 * _se[_n]["test"], (_n, _ch[_n], _se[_n])
# "by the rule the choice is the paper planner"; the train-only choice is the returns planner
assert budget["chosen"]["name"] == "H30 P200 I5" == budget["paper_budget"]
_cheap = budget["cheapest_within_tolerance"]
assert _cheap["train"] == "H30 P50 I3" and _cheap["test"] == "H30 P200 I5", _cheap
_t = budget_rows[_cheap["train"]]
assert (returns_planner.horizon, returns_planner.cem.population) == (30, 50)
assert (returns_planner.cem.iterations, returns_planner.cem.elites) == (3, _t["elites"])
# "one timed step per budget"; "the same seconds as 40/50/3 and 20/100/3, a third more
# evaluations"; "the rule orders by evaluations"; "15% of the paper planner by evaluations"
assert budget["cost_model"]["steps_timed"] == 1
_ev = {n: b["evaluations_per_env_step"] for n, b in budget_rows.items()}
_sec = {n: b["model_cpu_s_per_env_step"] for n, b in budget_rows.items()}
assert _ev["H40 P50 I3"] == _ev["H20 P100 I3"] == 30_000 and _ev["H30 P50 I3"] == 22_500
for _n in ("H40 P50 I3", "H20 P100 I3"):
    assert abs(_sec["H30 P50 I3"] / _sec[_n] - 1) < 0.02, _sec
assert budget["rule"].startswith("the cheapest budget (model evaluations per env step")
assert _ev["H30 P50 I3"] / _ev["H30 P200 I5"] == 0.15

# %% [markdown]
# The horizon is a length of time, $H \times 0.05$ s, and the right one depends on the
# pendulum. The two shortest test pendulums (length 0.2, which swing fastest) earn more with
# $H = 20$ than with the paper's 30, and less again with 40; the light, long ones (mass 0.4 to
# 0.7, length 1.3 to 1.8), which must be pumped, need the long horizon: each of them loses with
# $H = 20$ and gains with 40. A budget cheaper than the paper's loses on one kind or the other,
# and the test settings, far from the training box in both directions, hold both kinds.
#
# **bfloat16.** The planner's `precision="bfloat16"` runs the model's matrix products in
# bfloat16. The true physics has none, so its plans and returns are exactly unchanged (the
# bench checked it; `tests/test_oracle.py` too); what bfloat16 would change is a learned model's
# arithmetic. On the bench's CPU, which has no bfloat16 units, it is emulated: the bench
# measured a learned book-scale model's planner step about 14 times slower in bfloat16 (the
# first line below), while the decisions barely moved (in states of real test episodes, a
# trained book-scale `ria` model's candidate returns differed by well under 1% in the median
# and the elites were nearly the same), so on such a CPU float32 is the only sensible choice
# (`precision="auto"` picks it). The batching benchmark earlier in this chapter was measured
# on another machine, where bfloat16 ran about twice as fast as float32 (the second line):
# only a CPU with native bfloat16 units does that.

# %%
print(
    "planner step, bfloat16 / float32 time, planner-budget bench: "
    f"{budget['bfloat16']['first_action']['bfloat16_over_float32']:.1f}x"
)
if bench_file.exists():
    speedups = bench["speedup_over_one_at_a_time_float32"]
    bf16_gain = speedups["batched, bfloat16"] / speedups["batched, float32"]
    print(f"batched planning, bfloat16 speed-up over float32, batching bench: {bf16_gain:.1f}x")

# %% tags=["remove-cell"]
if bench_file.exists():
    assert 1.5 < bf16_gain < 2.5, speedups  # "about twice as fast"
_ps = per_setting_budget
_short = _ps.index[_ps["length"] == 0.2]
_long_light = _ps.index[(_ps["mass"] >= 0.4) & (_ps["mass"] <= 0.7) & (_ps["length"] >= 1.3)]
assert len(_short) == 2 and len(_long_light) == 6
assert (_ps.loc[_short, "20/100/3"] > _ps.loc[_short, "30/200/5 (paper)"]).all()
assert (_ps.loc[_short, "40/100/3"] < _ps.loc[_short, "30/200/5 (paper)"]).all()
assert (_ps.loc[_long_light, "20/100/3"] < _ps.loc[_long_light, "30/200/5 (paper)"]).all()
assert (_ps.loc[_long_light, "40/100/3"] > _ps.loc[_long_light, "30/200/5 (paper)"]).all()
_bf = budget["bfloat16"]
assert _bf["oracle"]["max_abs_episode_difference"] == 0.0
assert not _bf["native_bfloat16_on_this_cpu"]
assert 10 < _bf["first_action"]["bfloat16_over_float32"] < 20, _bf["first_action"]
assert _bf["candidate_returns"]["median_relative_difference"] < 0.01
assert _bf["candidate_returns"]["mean_elite_overlap"] > 0.9


# %% [markdown]
# ## How many iterations? A pilot, read by a rule fixed before it ran
#
# The `returns` preset (`Config.for_scale("returns")`) runs Algorithm 1 with the planner just
# chosen. Iteration 0 collects 5 episodes with random actions, every later iteration 5 more
# with the MPC agent in freshly drawn training settings, and the model trains on all the data
# so far, with the study's networks, losses, $\beta$ and $M = 5$. How many iterations does a
# fair zero-shot return need? We read it from return curves (test return after each
# iteration, the paper's Figure 4), by a rule fixed before any curve was run: **the smallest
# number of iterations after which `ria`'s curve stays within 10% of its best point**
# (`iterations_to_plateau`), capped by a budget of 20 minutes a run.
#
# The pilot: `ria` and `pets`, seed 0, eight iterations, each curve point on 4 test settings
# (the first of each group), then the final evaluation on all 16, stored in
# `results/returns_pilot/`.
#
# :::{admonition} The pilot's command and commit
# :class: dropdown
# `ria sweep --scale returns --envs pendulum --methods ria,pets --seeds 0 --iterations 8
# --curve-settings 4 --curve-every 1 --out results/returns_pilot`, run at commit 460934c,
# clean tree. At that commit the same knobs were spelt `--set iterations=8`, and
# `curve_every=1` (a point after every iteration) was the preset's only curve.
# :::

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The returns pilot: test return after each iteration of Algorithm 1 for ria and pets, seed 0, each point on 4 test settings.", "name": "fig-returns-pilot"}, "image": {"alt": "Line plot of the zero-shot test return against the iteration, one line for ria and one for pets; ria climbs to its best point at the last iteration."}}
PILOT = Path("..") / "results" / "returns_pilot"
pilot_curves = load_return_curves(PILOT)
pilot_curves = pilot_curves[pilot_curves["env"] == "pendulum"]
display(plot_return_curves(PILOT, "pendulum"))
plt.close("all")

# %% tags=["hide-input"]
pilot_table = pilot_curves.pivot_table(index="iteration", columns="method", values="test_return")
display(pilot_table.round(0))
plateau = {m: iterations_to_plateau(pilot_table[m].to_numpy()) for m in pilot_table}
for m, (n, rising) in plateau.items():
    print(
        f"{m}: iterations by the rule: "
        + ("none (the curve leaves the band again)" if n is None else str(n))
        + (", best point the last: a lower bound" if rising else "")
    )
pilot_runs = load_results(PILOT).set_index("method")
pilot_final = {m: float(pilot_runs.loc[m, "test_return"]) for m in ("ria", "pets")}
print(
    "final return on all 16 test settings: "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_final.items())
    + f" (paper: RIA {TEST_RETURNS['pendulum']['RIA']:.1f}, "
    + f"PETS {TEST_RETURNS['pendulum']['PETS']:.1f})"
)
pilot_settings = load_setting_returns(PILOT).pivot_table(
    index="setting", columns="method", values="test_return"
)
ria_ahead = int((pilot_settings["ria"] > pilot_settings["pets"]).sum())
print(f"ria's return above pets' in {ria_ahead} of the {len(pilot_settings)} test settings")
pilot_minutes = {}
for m in ("ria", "pets"):
    _it = read_iterations(run_dir_for(PILOT, "pendulum", m, 0))
    _parts = {
        part: sum(i.get(f"{part}_seconds") or 0.0 for i in _it)
        for part in ("collect", "train", "return")
    }
    _metrics = read_metrics(run_dir_for(PILOT, "pendulum", m, 0))
    _parts["final"] = _metrics["wall_time"]["evaluate_returns"]
    pilot_minutes[m] = {k: round(v / 60, 1) for k, v in _parts.items()}
display(pd.DataFrame(pilot_minutes).T.rename(columns={"return": "curve points"}))

pilot_gap = {
    m: (pilot_final[m.lower()] - paper) / abs(paper)
    for m, paper in ((name, TEST_RETURNS["pendulum"][name]) for name in ("RIA", "PETS"))
}
print(
    "against the paper: "
    + ", ".join(f"{m} {g:+.0%}" for m, g in pilot_gap.items())
    + f"; ria - pets {pilot_final['ria'] - pilot_final['pets']:.0f} here, "
    + f"{TEST_RETURNS['pendulum']['RIA'] - TEST_RETURNS['pendulum']['PETS']:.0f} in the paper"
)

# %% tags=["remove-cell"]
assert PLATEAU_TOLERANCE == 0.1  # "within 10% of its best point"
assert len(pilot_table) == 8 and set(pilot_table) == {"ria", "pets"}
assert (pilot_curves["settings"].iloc[:-1] == 4).all() or (pilot_curves["settings"] == 4).all()
assert plateau["ria"] == (8, True), plateau  # "at least 8: its best point is its last"
assert plateau["pets"][0] is None, plateau  # "leaves the band again"
assert pilot_table["pets"].idxmax() < 7  # pets' best before the last iteration
assert pilot_final["ria"] > pilot_final["pets"]
assert ria_ahead == len(pilot_settings) == 16
_total = {m: sum(v.values()) for m, v in pilot_minutes.items()}
assert all(t > 40 for t in _total.values()), _total  # "over 40 minutes a run", "twice the budget"
assert all(v["collect"] + v["return"] > 2 * v["train"] for v in pilot_minutes.values())

# "ria below the paper's RIA by about a tenth; pets above the paper's PETS; a smaller gap"
assert -0.15 < pilot_gap["RIA"] < -0.05, pilot_gap
assert pilot_gap["PETS"] > 0.1, pilot_gap
_gap_here = pilot_final["ria"] - pilot_final["pets"]
_gap_paper = TEST_RETURNS["pendulum"]["RIA"] - TEST_RETURNS["pendulum"]["PETS"]
assert 0 < _gap_here < 0.7 * _gap_paper, (_gap_here, _gap_paper)

# %% [markdown]
# What the pilot shows, and what it does not:
#
# - **`ria`'s curve was still rising at the eighth iteration**: its best point is its last, so
#   the rule asks for at least 8 iterations and cannot yet say how many more. `pets` reached
#   its best point earlier and fell out of the 10% band again, so the rule gives no count for
#   it; one seed and 4 settings per point make each point noisy.
# - On all 16 test settings after eight iterations, `ria` earned more than `pets` in every
#   setting. Against the paper (the printed line): `ria` ends about a tenth below the paper's
#   RIA, while `pets` ends *above* the paper's PETS, so the gap between the two is smaller
#   than the paper's. That is one seed of each: not a verdict, which needs the stored
#   table's seeds and the paired intervals of R6.
# - **The cost decides the protocol.** A pilot run took over 40 minutes of one core (the last
#   table, in minutes; the runs shared the machine with other jobs, so these are upper
#   bounds), and planning, the MPC collection and the curve points, took most of it, not the
#   training. What a run costs on a machine that does nothing else is measured next.
#
# `python bench/returns_cost.py` ran the `returns` preset for two iterations on an otherwise
# idle machine, one thread, and timed each phase from the run's own clocks
# (`bench/results/returns_cost.json`). Every iteration after the first costs the same, so the
# phases project the cost of a run of $N$ iterations, with a curve point after each iteration
# (the figure above) or without (only the final evaluation on every test setting):

# %% tags=["hide-input"]
cost = json.loads((Path("..") / "bench" / "results" / "returns_cost.json").read_text())
print(
    f"{cost['processor']}, {cost['threads']} thread, {cost['date']}; "
    f"curve points on {cost['curve_settings']} settings, final evaluation on "
    f"{cost['test_settings']}"
)
phase_minutes = {
    k: round(v / 60, 1) for k, v in cost["seconds"].items() if k != "whole run, measured"
}
display(pd.DataFrame(phase_minutes, index=["minutes"]))
projection = pd.DataFrame(cost["projection"]).T.astype(float).round(1)
projection.index = projection.index.astype(int).rename("iterations")
display(projection.T)
fits = {
    label: int(projection.index[projection[label] <= cost["budget_minutes"]].max())
    for label in projection.columns
}
print(f"most iterations within {cost['budget_minutes']:.0f} minutes: {fits}")

# %% tags=["remove-cell"]
_cols = list(projection.columns)
_with, _without = _cols[0], _cols[1]
assert "with a curve point" in _with and "without" in _without
assert cost["threads"] == 1 and cost["test_settings"] == 16 and cost["budget_minutes"] == 20
_ph = cost["seconds"]
# "planning, not training, takes most of it": collection and a curve point each cost more
# than an iteration's training, and the final evaluation more than any other phase
assert _ph["MPC collection"] > 2 * _ph["train"] and _ph["curve point"] > 2 * _ph["train"]
assert _ph["final evaluation"] > max(_ph["MPC collection"], _ph["curve point"])
assert fits[_with] == 3 and fits[_without] == 5, fits  # the bullets below
assert projection.loc[8, _with] > 35 and projection.loc[8, _without] > 25
assert _ph["final evaluation"] / 60 > 6  # "more than 6 minutes"

# %% [markdown]
# So within the 20 minutes a run has, the protocol affords **3 iterations with a curve point
# after each, or 5 with only the final evaluation**; the final evaluation on all 16 test
# settings, one episode each, takes more than 6 minutes by itself. The rule asks for at least
# 8 iterations, which would cost more than 35 minutes with the curve and more than 25 without.
# The budget and the rule cannot both hold with this planner. What the stored returns table
# gives up, fewer iterations than the curve asks for, a curve on fewer points, a cheaper
# planner, or a longer budget, is a choice that has to be made and stated before its runs.


# %% [markdown]
# ## The protocol of the returns table, and how it will be read (fixed before its runs)
#
# **The choice: fewer iterations, and a curve on fewer points.** The planner stays the one
# chosen above, $H = 30$ with 50 candidates and 3 iterations: the cheapest budget within 3% of
# the paper planner on the training settings. It is not free: the rule over both splits picked
# the paper planner itself, and on the test settings this planner loses about a tenth of the
# paper planner's return (the budget table's "test change"). A still cheaper planner would
# lose more, and change what every return means; a longer budget would not fit the table's 40
# runs on two cores. So the `returns` preset runs **5 iterations**, with a curve point after
# iterations 0 and 2 on 4 test settings (one per group, `curve_every=2`, `curve_settings=4`).
# The last point is read from the final evaluation in the same 4 settings. That final
# evaluation plans in all 16 test settings, one episode each, and gives the table its returns;
# the episodes (their seeds) are the same for every method. Its cost, projected from the
# measured phases above (`projected_run_seconds`):

# %% tags=["remove-cell"]
# "loses about a tenth on the test settings"; the rule's pick over both splits is the paper's.
_returns_budget = budget_rows["H30 P50 I3"]
assert -0.15 < _returns_budget["change_vs_paper"]["test"] < -0.08, _returns_budget
assert _returns_budget["change_vs_paper"]["train"] >= -0.03, _returns_budget
assert budget["chosen"]["name"] == "H30 P200 I5"

# %% tags=["hide-input"]
chosen = Config.for_scale("returns")
chosen_minutes = projected_run_seconds(cost["seconds"], chosen) / 60
print(
    f"returns preset: {chosen.iterations} iterations, {planned_curve_points(chosen)} planned "
    f"curve points on {chosen.curve_settings} settings (curve_every={chosen.curve_every}), "
    f"final evaluation on all 16: {chosen_minutes:.1f} minutes of one core"
)
pilot_at_chosen = pilot_table.loc[chosen.iterations - 1]
print(
    f"the pilot after iteration {chosen.iterations - 1} (4 settings): "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_at_chosen.items())
    + "; after iteration 7: "
    + ", ".join(f"{m} {v:.0f}" for m, v in pilot_table.iloc[-1].items())
)

# %% tags=["remove-cell"]
assert chosen.iterations == 5 and planned_curve_points(chosen) == 2
assert chosen.curve_every == 2 and chosen.curve_settings == 4 and chosen.eval_settings is None
assert chosen.eval_episodes_per_setting == 1
assert 20 < chosen_minutes < 21.5  # "about 21 minutes, 5% over the 20"
assert chosen.iterations < plateau["ria"][0]  # fewer than the rule asks for
assert pilot_at_chosen["ria"] > pilot_at_chosen["pets"]
assert pilot_table["ria"].iloc[-1] > pilot_at_chosen["ria"]  # ria still climbs after it

# %% [markdown]
# About 21 minutes of one core, 5% over the budget: the one overrun we accept, for a curve
# with three points instead of none. **What it gives up:** the table compares the methods
# after 5 iterations of Algorithm 1 (5 random-action and 20 MPC episodes), where the pilot's
# `ria` curve was still climbing (printed: its return rose further by iteration 7). It
# measures which method plans best from a small amount of data on unseen dynamics, not
# which one ends highest. The paper's Table 1 is read after 20 iterations of 10 episodes (the
# authors' schedule). A method that learns more slowly but ends higher would rank lower here
# than in the paper.
#
# **How the table will be read, decided now.** For each comparison the paper ranks (RIA
# above no-intervention, CaDM, TMCL with and without its adaptation, and PETS), the paired
# difference of the mean test return, RIA minus the other method, over the seeds both ran
# (the same data seed and evaluation episodes per seed); a 95% Student-t interval, corrected
# with Holm's method over those five comparisons, the machinery of R6. The verdict:
# **agrees** with the paper when the corrected interval lies above zero, **contradicts** it
# when below, **undecided** otherwise; RIA against the true-label oracle is shown and not
# ranked, as the paper calls them comparable. Seeds: 10 for `ria`, 5 for every other method
# (`results/returns.sh`); while fewer are stored, R6 says how many each verdict rests
# on. The spread of returns over settings and episodes that R6 prints says what the
# reference code's 10 episodes per test setting would add.
