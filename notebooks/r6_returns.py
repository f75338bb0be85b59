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
# # Research record: returns, per test group and on HalfCheetah
#
# The study trains on random-action data and runs no planner, so it measures no returns.
# The returns runs do: Algorithm 1 at the `returns` preset, whose protocol and reading
# R9 fixed before they ran ("The protocol of the returns table"). That is 5
# iterations: iteration 0 collects 5 random-action episodes, iterations 1-4 collect 5 MPC
# episodes each in freshly drawn training settings. The networks, losses, $\beta$ and
# $M = 5$ are the study's. The final evaluation covers all 16 test settings, one episode
# each, the same episodes for every method. The runs are stored in `results/returns/`
# (`bash results/returns.sh`, resumable). `ria report results/returns` prints this page's
# tables and writes `results/returns/pendulum/returns.png`.

# %% tags=["hide-input"]
# %matplotlib inline
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Markdown, display

from ria_core import (
    RETURN_PAIRS,
    Config,
    cached_run,
    check,
    check_form,
    group_errors,
    group_return_comparisons,
    group_returns,
    holm_levels,
    load_results,
    load_setting_returns,
    paper,
    plot_forest,
    plot_return_curves,
    return_comparisons,
    return_group_names,
    returns_table,
    setting_returns_table,
    solutions_enabled,
    t_interval,
)
from ria_core.experiment.control import control_text
from ria_core.experiment.record_hc_returns import (
    HC_PLANNED,
    hc_models,
    hc_order_text,
    hc_owed,
    hc_paper_order,
    hc_thin,
    summary_text,
)
from ria_core.experiment.record_returns import (
    comparison_lines,
    comparison_view,
    episode_sd,
    episode_twice,
    error_return_correlation,
    error_return_text,
    family_line,
    gaps_split,
    gaps_text,
    group_rho,
    group_text,
    missing_pairs,
    paper_gap_table,
    pets_text,
    plot_error_return,
    provenance_line,
    ranked_reading,
    return_order,
)
from ria_core.experiment.record_text import say

RESULTS = Path("..") / "results"
RETURNS, PILOT = RESULTS / "returns", RESULTS / "returns_pilot"
_returns_all = load_results(RETURNS)  # both families; each section reads its own
# The known-parameters control (issue 39) has runs of its own, made later at another commit;
# it is read in its own section, and every table of the methods the paper ranks leaves it out.
control_runs = _returns_all[_returns_all["method"] == "known_params"]
_returns_all = _returns_all[_returns_all["method"] != "known_params"]
returns_runs = _returns_all[_returns_all["env"] == "pendulum"]
hc_runs = _returns_all[_returns_all["env"] == "halfcheetah"]
study = load_results(RESULTS / "earlier" / "study")

# %% [markdown]
# ## The pendulum's returns table

# %% tags=["hide-input"]
say(provenance_line(returns_runs))
display(returns_table(returns_runs, "pendulum"))

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The pendulum's returns runs: test return against iteration of Algorithm 1, one line per method (mean over seeds).", "name": "fig-record-return-curves"}, "image": {"alt": "Line plot of test return against iterations 0 to 4, one coloured line per method; the returns rise from iteration 0 and the lines lie close together by iteration 4."}}
display(plot_return_curves(RETURNS, "pendulum"))
plt.close("all")

# %% tags=["hide-input"]
_hc_cost = json.loads(
    (Path("..") / "bench" / "results" / "returns_cost-halfcheetah.json").read_text()
)
say(
    f"HalfCheetah: one run of the same preset costs about {_hc_cost['protocol_minutes']:.0f} "
    "minutes of one core (bench/results/returns_cost-halfcheetah.json, projected from its "
    f"measured phases), so the last lines of results/returns.sh, ria, cadm and pets at 3 seeds "
    f"each, take about {9 * _hc_cost['protocol_minutes'] / 60:.0f} hours of one core; "
    f"{len(hc_runs)} of those 9 runs are stored (the HalfCheetah section below reads them), "
    "so the tables up to there read the pendulum only."
)
say("Test return per test setting (mass, length), mean over seeds:")
display(setting_returns_table(RETURNS, "pendulum").round(0))

# %% tags=["remove-cell"]
assert returns_runs["commit"].nunique() == 1 and returns_runs["clean"].all()
assert (returns_runs["scale"] == "returns").all()
assert returns_runs["test_return"].notna().all() and study["test_return"].isna().all()

# %% [markdown]
# The comparisons the paper ranks, read as R9 fixed: RIA minus the other method per
# shared seed. Only the seeds both methods ran count, so a difference can take the other
# sign from the table's means over all of each method's seeds. Each has its 95% Student-t
# interval and the Holm-corrected one over the ranked pairs present, a family of its own
# (another measure, other runs than the study's fifteen); the verdict is read from the
# corrected interval. Of the six pairs, five are ranked by the paper. RIA against the
# true-label oracle is compared but not ranked (the paper calls the two comparable), so it
# stays out of the Holm family. A pair whose runs are not stored yet is named:

# %% tags=["hide-input"]
return_cmp = return_comparisons(returns_runs, "pendulum")
missing = missing_pairs(returns_runs)
display(comparison_view(return_cmp))
display(Markdown(comparison_lines(return_cmp)))
say("pairs with no runs stored yet: " + (", ".join(missing) if missing else "none"))

# %% tags=["hide-input"]
reading = ranked_reading(return_cmp, returns_runs)
display(Markdown(pets_text(reading)))

# %% tags=["remove-cell"]
assert reading["pets"]["n_seeds"] >= 3, reading["pets"]  # an interval, at the seeds stored
_ranked = reading["ranked"]
# every verdict of the Holm family is said
assert len(reading["agrees"]) + len(reading["contradicts"]) + len(reading["undecided"]) == len(
    _ranked
)
assert (
    reading["paper_gap"]
    == paper.TEST_RETURNS["pendulum"]["RIA"] - (paper.TEST_RETURNS["pendulum"]["PETS"])
)

# %% [markdown]
# How far is that from the paper? For each ranked pair whose two returns the paper's Table 1
# gives (it gives none for `no_intervention` and `tmcl_no_adapt`): the paper's gap (RIA's
# return minus the other's, after 20 iterations) beside ours, and whether our Holm interval
# contains it. Then the order of the methods' mean returns here:

# %% tags=["hide-input"]
paper_gaps = paper_gap_table(_ranked)
display(paper_gaps.round(1))
_order = return_order(returns_runs)
say(
    "mean test return, highest first: "
    + ", ".join(f"{m} {v:.0f}" for m, v in _order.items())
    + f" (ria: {list(_order.index).index('ria') + 1} of {len(_order)})"
)
display(Markdown(gaps_text(paper_gaps, _order, _ranked)))

# %% tags=["remove-cell"]
# "smaller than the paper reports": every excluded gap lies above its interval.
_excluded, _ = gaps_split(paper_gaps)
for _p in _excluded:
    _row = _ranked.set_index("baseline").loc[_p.split(" − ")[1]]
    assert _row["ci_high_corrected"] < paper_gaps.loc[_p, "paper gap"], _p

# %% [markdown]
# The pilot's one seed (R9: RIA ahead of PETS by 290 after 8 iterations, in every
# test setting) would fit a gap that opens with more data; this table, stopped at 5
# iterations, cannot test that. The pair that asks whether the intervention helps planning
# is RIA against `no_intervention` (the same model and losses without eq. 6's weights and
# the dist loss); its line above gives its interval.
#
# What these verdicts can say: which method plans best on unseen dynamics after 5
# iterations of Algorithm 1 (5 random-action and 20 MPC episodes), one episode per test
# setting. Not which method ends highest after the paper's 20 iterations of 10 episodes,
# where the pilot's `ria` curve had not yet stopped climbing (R9). Each pair is read
# on the seeds both of its methods ran. R9's reading corrects over all five ranked
# pairs, at 10 seeds for `ria` and 5 for the others. `ria`'s five extra seeds enter its mean
# in the table, not the paired differences. The Holm family and the seeds each pair rests
# on:

# %% tags=["hide-input"]
say(family_line(_ranked))

# %% [markdown]
# (record-control)=
# ## The known-parameters control
#
# Could any context help the planner at this budget? `known_params` plans with the true
# parameters of each setting in place of a learned context. The rule that reads it was fixed
# in `results/control_rule.md` before its first run: `ria report` prints it.

# %% tags=["hide-input"]
say(control_text(pd.concat([returns_runs, control_runs]), "pendulum"))

# %% tags=["remove-cell"]
# Each control run at one commit from a clean tree, like the runs it is read beside.
if not control_runs.empty:
    assert control_runs["commit"].nunique() == 1 and control_runs["clean"].all()
    assert (control_runs["scale"] == "returns").all()

# %% [markdown]
# (record-error-return)=
# ## Does a better model plan better?
#
# Each run's test prediction error ({ref}`normalised <record-normalised-error>`, on held-out
# episodes of every test setting, as in the study) against its test return
# ({numref}`fig-record-error-return`):

# %% tags=["hide-input"] mystnb={"figure": {"caption": "The pendulum's returns runs: each run's normalised test prediction error against its test return, one dot per run, one colour per method.", "name": "fig-record-error-return"}, "image": {"alt": "Scatter plot, test prediction error on the horizontal axis and test return on the vertical, one coloured dot per run; the dots form no clear trend, and the tmcl_no_adapt runs sit at the largest errors."}}
display(plot_error_return(returns_runs))
plt.close("all")

# %% tags=["hide-input"]
error_return_corr, error_return_p = error_return_correlation(returns_runs)
say(
    f"rank correlation of test error and test return over the {len(returns_runs)} runs: "
    f"{error_return_corr:+.2f}"
)
display(Markdown(error_return_text(len(returns_runs), error_return_corr, error_return_p)))

# %% tags=["remove-cell"]
# The same statistic as pandas' Spearman correlation.
_pd_rho = returns_runs[["pred_normalised_test_mean", "test_return"]].corr(method="spearman")
assert abs(_pd_rho.iloc[0, 1] - error_return_corr) < 1e-9

# %% [markdown]
# (record-return-groups)=
# ## Returns per test group
#
# A run's mean test error, though, is an average over settings whose errors differ by orders
# of magnitude. The heaviest, shortest pendulums lie far outside the training range, and
# their errors dwarf the others'. So the mean says little about the settings where returns
# are won or lost. The same question **per test group** (four settings each), read after the
# tables above, so it decides nothing (raw intervals, no verdict): each method's mean return
# and test error in each group, RIA's paired difference of return against each other method
# there, and within each group the rank correlation of error and return over all runs.

# %% tags=["hide-input"]
group_names = return_group_names("pendulum")
_groups = list(group_names)
g_returns = group_returns(RETURNS, "pendulum")
g_errors = group_errors(RETURNS, "pendulum")
ret_by_group = g_returns.groupby("method")[_groups].mean().rename(columns=group_names)
err_by_group = g_errors.groupby("method")[_groups].mean().rename(columns=group_names)
display(Markdown("Test return per test group, mean over seeds (higher is better):"))
display(ret_by_group.T.round(0))
display(
    Markdown(
        "Test prediction error (normalised) per test group, mean over seeds (lower is better):"
    )
)
display(err_by_group.T.map("{:.3g}".format))

# %% [markdown]
# RIA minus each method, test return per test group, over the seeds both ran
# ({numref}`fig-record-group-forest`). This is exploratory: the colour and word at the right
# read each raw interval, and decide nothing.

# %% tags=["hide-input"] mystnb={"figure": {"caption": "RIA minus each other method, test return per pendulum test group, over the seeds both ran: mean paired difference and raw 95% t interval (no correction; exploratory, decides nothing).", "name": "fig-record-group-forest"}, "image": {"alt": "Forest plot with one panel per test group and one row per baseline; most intervals are wide and cross zero."}}
group_cmp = group_return_comparisons(RETURNS, "pendulum")
# No correction: the corrected interval drawn is the raw one.
_raw_only = group_cmp.assign(
    ci_low_corrected=group_cmp["ci_low"], ci_high_corrected=group_cmp["ci_high"]
)
display(
    plot_forest(
        _raw_only, group_names, raw_label="raw 95% interval", corrected_label="(no correction)"
    )
)
plt.close("all")

# %% tags=["hide-input"]
_both = g_returns.merge(g_errors, on=["env", "method", "seed"], suffixes=("_return", "_error"))
rho_all = group_rho(_both, group_names)
# tmcl_no_adapt has the largest errors and the lowest returns in most groups: without it,
# is there still a link?
rho_without = group_rho(_both[_both["method"] != "tmcl_no_adapt"], group_names)
display(
    Markdown(
        f"Rank correlation of test error and test return within each group, over the "
        f"{len(_both)} runs (and over the {int((_both['method'] != 'tmcl_no_adapt').sum())} "
        "without `tmcl_no_adapt`):"
    )
)
display(pd.concat({"all runs": rho_all, "without tmcl_no_adapt": rho_without}, axis=1).round(3))
_gdiff = group_cmp.pivot_table(index="metric", columns="baseline", values="mean_diff")
ria_ahead = [g for g in _groups if (_gdiff.loc[g] > 0).all()]
ria_behind = [g for g in _groups if (_gdiff.loc[g] < 0).all()]
display(
    Markdown(group_text(ria_ahead, ria_behind, rho_all, rho_without, group_names, error_return_p))
)

# %% tags=["remove-cell"]
assert set(_gdiff.columns) == {p.baseline for p in RETURN_PAIRS}, _gdiff.columns
assert set(ria_ahead).isdisjoint(ria_behind)
# "orders of magnitude": the heaviest, shortest group's errors against the other groups'.
_heavy = "group_3"
assert group_names[_heavy] == "mass 1.6-1.8, length 0.2-0.4"
_others = err_by_group.drop(columns=group_names[_heavy]).max(axis=1)
assert (err_by_group[group_names[_heavy]] > 10 * _others).all()

# %% [markdown]
# (record-episode-luck)=
# ## How much of a return is the luck of its episodes?
#
# One model, planned twice, tells. The pilot's seed-0 `ria` run (R9) and this table's
# seed-0 `ria` run trained alike, bit for bit, up to iteration 4: their loss logs agree to
# the last digit, and the curve points do not touch the training. So after iteration 4 they
# are one model. The pilot planned it in the 4 curve settings with its curve's episodes,
# this run in the same settings with its final evaluation's episodes (other start states):

# %% tags=["hide-input"]
same_model, twice = episode_twice(PILOT, RETURNS)
display(twice.round(0))
sd = episode_sd(twice)
# ddof=0, as the returns table's std (`returns_table`).
ria_seed_sd = float(returns_runs.loc[returns_runs["method"] == "ria", "test_return"].std(ddof=0))
say(
    f"same model: {same_model}; one episode's return varies by about {sd:.0f} (std) within a "
    f"setting; a run's mean over its 16 episodes then carries about {sd / 4:.0f} of episode "
    f"noise, over the paper's 160 (10 per setting) about {sd / np.sqrt(160):.0f}; the std of "
    f"ria's run means over its seeds (ddof = 0, as in the returns table): {ria_seed_sd:.0f}"
)

# %% tags=["remove-cell"]
assert same_model and len(twice) == 4
assert 230 <= sd < 240, sd  # "about 235", from 4 pairs
assert round(sd / 4) == 59 and round(sd / np.sqrt(160)) == 19  # the text
assert sd / 4 < ria_seed_sd  # episode noise of a run's mean below the seed spread
assert (sd / 4) ** 2 < 0.5 * ria_seed_sd**2  # "most of the spread is not the episodes"

# %% [markdown]
# The same model earned very different returns in two episodes of one setting (a swing-up
# that catches the pendulum early or late): about 235 in standard deviation, a rough figure
# from 4 pairs. Averaged over a run's 16 episodes that is about 59 of noise in the run's
# mean. That is less than the spread of `ria`'s means over its seeds, and less than half of
# that spread in variance: most of what separates two seeds is the model, not the episodes.
# Ten episodes per setting would cut the episode part to about 19 and leave the rest; more
# seeds, not more episodes, are what narrows an interval here.

# %% [markdown]
# (record-hc-returns)=
# ## HalfCheetah
#
# The last lines of `results/returns.sh` run the same preset on HalfCheetah for `ria`, `cadm`
# and `pets`, at seeds 0-2 (about an hour of one core a run, projected, printed above). How they are
# read was fixed, and committed, before the first of them landed. As for the pendulum's
# table: the difference RIA minus the other method per shared seed, with Holm's correction
# over the ranked pairs whose runs are stored (`ria − cadm` and `ria − pets` once all three
# methods have runs: a family of its own), and the verdict from the corrected interval. A
# pair at one shared seed has no interval.
#
# Few seeds make a wide interval. At two shared seeds the t interval has one degree of
# freedom. With both pairs stored, the pair with the smaller p is decided only when its mean
# difference exceeds 25.5 standard errors (Holm's first step). The other, once that one is
# decided, needs 12.7 (the raw 95% level). At three seeds the two steps need 6.2 and 4.3.
# The paper's returns (RIA 10,859, CaDM 5,877, PETS 1,721, after 20 iterations of 10
# episodes) are printed beside ours for their order only: 5 iterations of 5 episodes end far
# below them. Where the order differs, the table of each method's test prediction error
# beside its return shows whether the method with the better model planned better.

# %% tags=["hide-input"]
hc_seeds = hc_runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
say(f"HalfCheetah, of the {sum(HC_PLANNED.values())} planned runs: " + provenance_line(hc_runs))
# The planned runs not stored, by name: rerunning results/returns.sh makes only these.
_hc_owed = hc_owed(hc_seeds.to_dict())
say(
    "Planned and not stored: "
    + (
        ", ".join(_hc_owed) + f" (about {_hc_cost['protocol_minutes']:.0f} minutes of one core "
        "a run, projected; bash results/returns.sh makes only these)"
        if _hc_owed
        else "none"
    )
    + "."
)
hc_cmp = return_comparisons(hc_runs, "halfcheetah")
display(returns_table(hc_runs, "halfcheetah"))

# %% tags=["hide-input"] mystnb={"figure": {"caption": "HalfCheetah's returns runs: test return against iteration of Algorithm 1, one line per method (mean over seeds).", "name": "fig-record-hc-return-curves"}, "image": {"alt": "Line plot of test return against iterations 0 to 4 for ria, cadm and pets; every line stays far below the paper's returns, between a few hundred below and a few hundred above zero."}}
display(plot_return_curves(RETURNS, "halfcheetah"))
plt.close("all")

# %% tags=["hide-input"]
display(Markdown("Test return per test setting (mass, damping), mean over seeds:"))
display(setting_returns_table(RETURNS, "halfcheetah").round(0))
display(comparison_view(hc_cmp))
display(Markdown(comparison_lines(hc_cmp)))
_hc_missing = missing_pairs(hc_runs, HC_PLANNED)
display(
    Markdown(
        "Pairs with no runs stored yet: " + (", ".join(_hc_missing) if _hc_missing else "none.")
    )
)

# %% tags=["remove-cell"]
# The critical values the reading quotes, from the intervals the verdicts use: a sample whose
# mean has standard error 1 (at 2 and 3 seeds), its t interval at the raw 95% level and at the
# level Holm's first step gives the smaller p of two (the second step's is the raw level).
_first, _second = holm_levels([0.01, 0.02], 0.05)
assert np.isclose(_second, 0.95), _second
for _sample, (_raw, _holm) in {(-1.0, 1.0): (12.7, 25.5), (-1.0, 0.0, 1.0): (4.3, 6.2)}.items():
    _sample = np.array(_sample) * np.sqrt(len(_sample)) / np.std(_sample, ddof=1)  # se 1
    assert round(t_interval(_sample, 0.95)[1], 1) == _raw, _sample
    assert round(t_interval(_sample, float(_first))[1], 1) == _holm, _sample
# "5 iterations of 5 episodes end far below them": every run below the paper's lowest.
_lowest = min(paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in HC_PLANNED)
assert (hc_runs["test_return"] < _lowest).all(), (hc_runs["test_return"], _lowest)
assert hc_runs["commit"].nunique() == 1 and hc_runs["clean"].all()
assert (hc_runs["scale"] == "returns").all() and hc_runs["test_return"].notna().all()
assert set(hc_runs["method"]) <= set(HC_PLANNED), set(hc_runs["method"])
# "about an hour of one core a run"
assert 45 <= _hc_cost["protocol_minutes"] <= 75, _hc_cost
# every run evaluated on all 16 test settings, one episode each
_hc_settings_per_run = (
    load_setting_returns(RETURNS).query("env == 'halfcheetah'").groupby(["method", "seed"])
)["setting"].nunique()
assert (_hc_settings_per_run == 16).all(), _hc_settings_per_run

# %% tags=["hide-input"]
display(hc_models(hc_runs).round(3))
display(Markdown(hc_order_text(hc_runs, hc_cmp)))

# %% tags=["remove-cell"]
# The paper's returns as the reading quotes them.
_hc_paper = {m: paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in HC_PLANNED}
assert [round(_hc_paper[m]) for m in ("ria", "cadm", "pets")] == [10859, 5877, 1721], _hc_paper
# "Planned and not stored" names exactly the runs missing from the plan.
hc_complete = hc_runs.groupby("method")["seed"].nunique().to_dict() == HC_PLANNED
assert (not _hc_owed) == hc_complete, (_hc_owed, hc_complete)
assert len(_hc_owed) == sum(HC_PLANNED.values()) - len(hc_runs), _hc_owed
assert hc_paper_order() == ["ria", "cadm", "pets"]  # "RIA above CaDM above PETS"
_hc_ranked = hc_cmp[hc_cmp["paper_ranks"] & (hc_cmp["n_seeds"] > 1)]
_hc_decided = _hc_ranked[_hc_ranked["verdict"] != "undecided"]
assert set(_hc_decided["verdict"]) <= {"agrees", "contradicts"}, _hc_decided
# "decided at 2 seeds, from differences of ...": two differences, whose mean is the table's,
# and which lie close together (within a tenth of their mean's size).
for _b, _d in hc_thin(hc_runs, _hc_decided).items():
    _row = _hc_decided[_hc_decided["baseline"] == _b].iloc[0]
    assert len(_d) == 2 and np.isclose(np.mean(_d), _row["mean_diff"]), (_b, _d, _row)
    assert abs(_d[0] - _d[1]) < 0.1 * abs(np.mean(_d)), (_b, _d)

# %% [markdown]
# ## In one block
#
# Returns (the paper's Table 1) are measured at the `returns` protocol of R9, 5
# iterations of Algorithm 1 rather than the paper's 20, and read by the rule fixed there. The
# runs of `results/returns.sh` and their verdicts:

# %% tags=["hide-input"]
display(Markdown(summary_text(returns_runs, return_cmp, paper_gaps, hc_runs, hc_cmp)))

# %% [markdown]
# (record-live)=
# ## The current scale, live
#
# The runs that chapters 5-7 trained at the current scale (`RIA_SCALE`), reloaded from the
# build's cache and evaluated by the same code.

# %% tags=["hide-input"]
live = []
for method in ("ria", "no_intervention", "true_label"):
    _, metrics = cached_run(Config.for_scale(method=method), evaluate=True, progress=False)
    live.append(
        {
            "method": method,
            "scale": metrics["scale"],
            "test return": metrics["test_return"]["mean"],
            "pred. error (test)": metrics["prediction_error"]["test"],
            "pred. error (train)": metrics["prediction_error"]["train"],
        }
    )
display(pd.DataFrame(live).set_index("method").round(4))

# %% tags=["remove-cell"]
# The returns of the current scale's models are measured here, live.
assert all(pd.notna(row["test return"]) for row in live), live

# %% [markdown]
# ## Exercise
#
# **Exercise 1.** Table 1 of the paper lists an "improvement ratio" of RIA over the best
# baseline. For the pendulum, compute
# $(R_{\text{RIA}} - R_{\text{best}}) / |R_{\text{best}}|$ from
# `paper.TEST_RETURNS["pendulum"]`, where the best baseline is the higher of CaDM and TMCL.
# Then compute the same ratio from our mean returns (`return_order(returns_runs)`, methods
# `ria`, `cadm`, `tmcl`). Store the two as a tuple of floats `(paper_ratio, our_ratio)` in
# `answer_1`.

# %%
answer_1 = None  # your code here

# %% tags=["solution", "hide-input"]
# Solution (removed from the student edition; collapsed in the book)
if solutions_enabled():
    _p = paper.TEST_RETURNS["pendulum"]
    _best = max(_p["CaDM"], _p["TMCL"])
    _ours = return_order(returns_runs)
    _our_best = max(_ours["cadm"], _ours["tmcl"])
    answer_1 = ((_p["RIA"] - _best) / abs(_best), (_ours["ria"] - _our_best) / abs(_our_best))

# %%
check_form("answer_1", answer_1, kind="array", shape=(2,))

# %% tags=["grader", "remove-cell"]
# Grader's check (removed from the student edition and from the built page)
_g = return_order(returns_runs)
_g_best = max(_g["cadm"], _g["tmcl"])
expected_1 = np.array([0.15, (_g["ria"] - _g_best) / abs(_g_best)])
check(
    "answer_1",
    answer_1,
    expected_1,
    tol=0.005,
    hint="(R_RIA - R_best) / |R_best|, with R_best the higher of CaDM and TMCL; returns are "
    "negative, hence the absolute value",
)

# %% [markdown]
# **Question 2 (interpretation).** Your two ratios differ in sign or size. Using this page's
# Holm intervals and its episode-noise estimate, say whether our ratio is evidence against
# the paper's, and what the returns runs would need to decide it. Answer in two or three
# sentences in the cell below.

# %% [markdown]
# *Your answer here.*

# %% [markdown] tags=["solution"]
# :::{admonition} Model answer (for instructors)
# :class: dropdown
# A ratio of means carries none of the seed-to-seed spread: the Holm intervals of the ranked
# pairs are what decide. On the pendulum they exclude the paper's gaps to CaDM and PETS,
# though not to TMCL (the table of paper gaps), so at this protocol RIA's lead over those two
# is smaller than the paper reports. But the protocol is 5 iterations, not the paper's 20, so this does not test the
# paper's number; and since a run's episode noise (about 59) is well below the spread of
# `ria`'s seeds, more seeds, not more episodes, would narrow the intervals.
# Full credit: says the ratio has no interval, cites the paired/Holm intervals, and names the
# protocol difference (5 against 20 iterations) or the seed count as what limits the reading.
# :::

# %% tags=["remove-cell"]
# The model answer: the paper's gaps to CaDM and PETS lie outside our Holm intervals, TMCL's
# inside, and the episode noise of a run's mean is below the seed spread (asserted above).
_outside = set(paper_gaps.index[~paper_gaps["contains the paper gap"]])
assert _outside == {"ria − cadm", "ria − pets"} and "ria − tmcl" in paper_gaps.index, paper_gaps
assert round(sd / 4) == 59 and sd / 4 < ria_seed_sd
