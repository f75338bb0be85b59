"""Reading the returns runs (``results/returns``, the paper's Table 1) for the research record.

* :func:`comparison_view` and :func:`comparison_lines`: a family's paired comparisons of test
  return as a table and in words (:data:`RETURN_WORDS`);
* :func:`ranked_reading`, :func:`pets_text`, :func:`decided_sentence`: the pendulum's
  Holm verdicts over the ranked pairs, in words;
* :func:`paper_gap`, :func:`paper_gap_table`, :func:`gaps_text`: our differences beside the
  paper's gaps;
* :func:`plot_error_return`, :func:`error_return_text`: does a better model plan better;
  :func:`group_rho`, :func:`group_text`: the same per test group;
* :func:`episode_twice`: one model planned twice, the episode part of a return's spread;

HalfCheetah's returns runs are read in :mod:`ria_core.experiment.record_hc_returns`.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy.stats import spearmanr

from ria_core import paper
from ria_core.analysis.plots import method_colors
from ria_core.experiment.record_text import name_list
from ria_core.experiment.report import RETURN_PAIRS
from ria_core.experiment.results import load_losses, load_setting_returns
from ria_core.experiment.run_folder import read_iterations, run_dir_for

RETURN_WORDS: dict[str, str] = {
    "agrees": "RIA earns more, as the paper says",
    "contradicts": "{baseline} earns more, against the paper",
    "undecided": "not shown at {n} seeds (the interval contains 0)",
    "one seed": "no interval yet (one shared seed)",
    "first better": "RIA earns more (the paper does not rank this pair)",
    "second better": "{baseline} earns more (the paper does not rank this pair)",
}
"""What a return comparison's verdict says, in words (keys: :func:`return_word`)."""

PENDULUM_PLANNED: dict[str, int] = {p.baseline: 5 for p in RETURN_PAIRS} | {"ria": 10}
"""Seeds per method of the pendulum's returns runs in ``results/returns.sh``."""


def return_word(row: pd.Series) -> str:
    """The key of :data:`RETURN_WORDS` for a comparison: its verdict, or "one seed"."""
    return row["verdict"] if row["n_seeds"] > 1 else "one seed"


def verdict_words(row: pd.Series) -> str:
    """A return comparison's verdict in words (:data:`RETURN_WORDS`)."""
    return RETURN_WORDS[return_word(row)].format(baseline=row["baseline"], n=row["n_seeds"])


def interval_texts(lows, highs) -> list[str]:
    """ "[-12, +34]" per row; "n/a" where one shared seed leaves no interval."""
    return [
        "n/a" if pd.isna(a) else f"[{a:+.0f}, {b:+.0f}]" for a, b in zip(lows, highs, strict=True)
    ]


def comparison_view(cmp: pd.DataFrame) -> pd.DataFrame:
    """A family's paired comparisons of test return to display: per pair the shared seeds, the
    mean difference, the raw and the Holm intervals and the verdict."""
    return (
        cmp.assign(
            pair=cmp["method"] + " − " + cmp["baseline"],
            mean=cmp["mean_diff"].map("{:+.0f}".format),
            raw=interval_texts(cmp["ci_low"], cmp["ci_high"]),
            holm=interval_texts(cmp["ci_low_corrected"], cmp["ci_high_corrected"]),
        )
        .set_index("pair")[["n_seeds", "mean", "raw", "holm", "verdict"]]
        .rename(columns={"raw": "95% interval", "holm": "Holm interval"})
    )


def comparison_lines(cmp: pd.DataFrame) -> str:
    """Markdown: one line per pair of ``cmp`` that says what its verdict reads."""

    def interval(r):
        if r["n_seeds"] <= 1:
            return ": "
        if r["paper_ranks"]:
            return (
                f", Holm interval [{r['ci_low_corrected']:+.0f}, {r['ci_high_corrected']:+.0f}]: "
            )
        return (
            f", 95% interval [{r['ci_low']:+.0f}, {r['ci_high']:+.0f}] (not ranked, so not "
            "corrected): "
        )

    return "\n".join(
        f"- RIA − {r['baseline']}: {r['mean_diff']:+.0f} over {r['n_seeds']} "
        + ("seed" if r["n_seeds"] == 1 else "seeds")
        + interval(r)
        + verdict_words(r)
        + "."
        for _, r in cmp.iterrows()
    )


def missing_pairs(runs: pd.DataFrame, planned=None) -> list[str]:
    """The pairs of :data:`RETURN_PAIRS` (of methods in ``planned``, if given) whose baseline
    has no run in ``runs``."""
    present = set(runs["method"])
    return [
        f"ria − {p.baseline}"
        for p in RETURN_PAIRS
        if (planned is None or p.baseline in planned) and p.baseline not in present
    ]


def provenance_line(runs: pd.DataFrame) -> str:
    """The runs stored, their commits, whether every tree was clean, the seeds per method."""
    seeds = runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
    return (
        f"{len(runs)} runs stored; commits: "
        + ", ".join(c[:10] for c in sorted(runs["commit"].unique()))
        + f"; clean tree: {bool(runs['clean'].all())}; seeds per method: "
        + "; ".join(f"{m} {s}" for m, s in seeds.items())
    )


def ranked_reading(cmp: pd.DataFrame, runs: pd.DataFrame, env: str = "pendulum") -> dict:
    """The Holm verdicts of the ranked pairs of ``cmp`` with an interval, sorted by kind, with
    what the text says of RIA against PETS (its row, the paper's gap, whether the interval
    excludes that gap and is far wider than the difference)."""
    with_interval = cmp[cmp["n_seeds"] > 1]  # a pair at one shared seed has none
    ranked = with_interval[with_interval["paper_ranks"]]  # the Holm family
    undecided = ranked[ranked["verdict"] == "undecided"]
    half = (undecided["ci_high_corrected"] - undecided["ci_low_corrected"]) / 2
    pets = cmp.set_index("baseline").loc["pets"]
    gap = paper_gap("pets", env)
    return {
        "ranked": ranked,
        "undecided": undecided,
        "agrees": list(ranked.loc[ranked["verdict"] == "agrees", "baseline"]),
        "contradicts": list(ranked.loc[ranked["verdict"] == "contradicts", "baseline"]),
        "far_wider": bool((half > 2 * undecided["mean_diff"].abs()).all()),
        "complete": runs.groupby("method")["seed"].nunique().to_dict() == PENDULUM_PLANNED,
        "pets": pets,
        "paper_gap": gap,
        "excludes_gap": bool(pets["ci_high_corrected"] < gap),
        "pets_wide": bool(
            (pets["ci_high_corrected"] - pets["ci_low_corrected"]) / 2 > 2 * abs(pets["mean_diff"])
        ),
    }


def decided_sentence(reading: dict) -> str:
    """What the Holm verdicts of the ranked pairs (:func:`ranked_reading`) say, in words."""
    agrees, contradicts, undecided = reading["agrees"], reading["contradicts"], reading["undecided"]
    decided = []
    if agrees:
        decided.append(f"RIA earns more than {name_list(agrees)}, as the paper says")
    if contradicts:
        decided.append(f"{name_list(contradicts)} earn(s) more than RIA, against the paper")
    if decided:
        n = len(agrees) + len(contradicts)
        text = f"**{n} of the {len(reading['ranked'])} ranked pairs are decided**: "
        text += "; ".join(decided)
        text += f"; the other {len(undecided)} are not shown" if len(undecided) else ""
    else:
        text = "**No ranked pair is decided" + ("" if reading["complete"] else " yet") + "**"
    if not len(undecided):
        return text + "."
    wide = "is far wider than its mean difference" if reading["far_wider"] else "contains 0"
    which = "every undecided pair's corrected interval" if decided else "every corrected interval"
    return text + f": {which} {wide}."


PETS_WORDS = {
    "undecided": "neither is shown to plan better than the other at these seeds",
    "agrees": "RIA plans better than PETS here, as the paper says",
    "contradicts": "PETS plans better than RIA here, against the paper",
}


def pets_text(reading: dict) -> str:
    """Markdown: RIA against PETS, and then :func:`decided_sentence`."""
    pets = reading["pets"]
    return (
        f"**RIA against PETS ({pets['n_seeds']} shared seeds):** after 5 iterations their "
        f"mean returns differ by {pets['mean_diff']:+.0f} per seed (RIA minus PETS). The "
        f"Holm interval, [{pets['ci_low_corrected']:+.0f}, {pets['ci_high_corrected']:+.0f}] "
        f"over the {len(reading['ranked'])} ranked pairs"
        + ("" if reading["complete"] else " with an interval so far")
        + ", is "
        + ("far wider than that difference" if reading["pets_wide"] else "not much wider")
        + ". It "
        + ("excludes" if reading["excludes_gap"] else "contains")
        + f" a lead as large as the paper's ({reading['paper_gap']:.1f}, after 20 iterations): "
        + PETS_WORDS[pets["verdict"]]
        + ". "
        + decided_sentence(reading)
    )


def paper_gap(baseline: str, env: str = "pendulum") -> float | None:
    """RIA's return minus ``baseline``'s in the paper's Table 1 (None where it gives none)."""
    returns = paper.TEST_RETURNS[env]
    name = paper.METHOD_NAMES.get(baseline)
    return returns["RIA"] - returns[name] if name in returns else None


def paper_gap_table(ranked: pd.DataFrame, env: str = "pendulum") -> pd.DataFrame:
    """Per ranked pair whose two returns the paper gives: the paper's gap, our mean difference,
    our Holm interval and whether it contains the paper's gap."""
    rows = []
    for _, r in ranked.iterrows():
        gap = paper_gap(r["baseline"], env)
        if gap is None:
            continue
        rows.append(
            {
                "pair": f"ria − {r['baseline']}",
                "paper gap": gap,
                "our mean difference": r["mean_diff"],
                "Holm interval": f"[{r['ci_low_corrected']:+.0f}, {r['ci_high_corrected']:+.0f}]",
                "contains the paper gap": bool(
                    r["ci_low_corrected"] <= gap <= r["ci_high_corrected"]
                ),
            }
        )
    return pd.DataFrame(rows).set_index("pair")


def return_order(runs: pd.DataFrame) -> pd.Series:
    """Each method's mean test return, highest first."""
    return runs.groupby("method")["test_return"].mean().sort_values(ascending=False)


def gap_list(gaps: pd.DataFrame, pairs) -> str:
    """ "`ria − cadm` (+123)" for each of ``pairs`` (rows of :func:`paper_gap_table`)."""
    items = [f"`{p}` ({gaps.loc[p, 'paper gap']:+.0f})" for p in pairs]
    if not items:
        return "none"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def gaps_split(gaps: pd.DataFrame) -> tuple[list[str], list[str]]:
    """The pairs of :func:`paper_gap_table` whose interval excludes the paper's gap, and the
    others."""
    inside = gaps["contains the paper gap"]
    return list(gaps.index[~inside]), list(gaps.index[inside])


def gaps_text(gaps: pd.DataFrame, order: pd.Series, ranked: pd.DataFrame) -> str:
    """Markdown: where ``ria``'s mean return ranks, and which of the paper's gaps our corrected
    intervals exclude."""
    excluded, kept = gaps_split(gaps)
    rank = list(order.index).index("ria") + 1
    below = list(ranked.loc[ranked["mean_diff"] < 0, "baseline"])
    return (
        f"Here `ria`'s mean return ranks {rank} of {len(order)}. Its mean difference "
        f"is negative against {name_list(below) + ' among' if below else 'none of'} the ranked "
        "baselines. Of the paper's gaps, our corrected intervals **exclude** "
        + gap_list(gaps, excluded)
        + ", and contain "
        + gap_list(gaps, kept)
        + "."
        + (
            " Where an interval excludes the paper's gap, RIA's lead at this protocol is "
            "smaller than the paper reports, whatever its sign."
            if excluded
            else ""
        )
    )


def family_line(ranked: pd.DataFrame) -> str:
    """The Holm family of the returns' ranked pairs and the seeds each pair rests on."""
    n_ranked = sum(p.paper_ranks for p in RETURN_PAIRS)
    seeds = sorted({int(n) for n in ranked["n_seeds"]})
    return (
        f"ranked pairs in the Holm family: {len(ranked)} of {n_ranked}; shared seeds per pair: "
        + ", ".join(map(str, seeds))
        + (
            " (the whole family, so further runs narrow the intervals only through more seeds)"
            if len(ranked) == n_ranked
            else " (fewer comparisons than the protocol's: each landing pair widens the others)"
        )
    )


def plot_error_return(runs: pd.DataFrame) -> Figure:
    """Each run's normalised test prediction error against its test return, one colour per
    method (the book's colours)."""
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    colours = method_colors(runs["method"].unique())
    for method, sub in runs.groupby("method"):
        ax.scatter(
            sub["pred_normalised_test_mean"],
            sub["test_return"],
            label=method,
            s=25,
            color=colours[method],
        )
    ax.set(
        xlabel="test prediction error (normalised; lower is better)",
        ylabel="test return (higher is better)",
        title="returns runs: model error against return, one dot per run",
    )
    ax.legend(fontsize="small")
    return fig


def error_return_correlation(runs: pd.DataFrame) -> tuple[float, float]:
    """Spearman's rank correlation of the runs' test error and test return, and its p."""
    rho, p = spearmanr(runs["pred_normalised_test_mean"], runs["test_return"])
    return float(rho), float(p)


def error_return_text(n: int, rho: float, p: float) -> str:
    """Markdown: what the rank correlation of error and return over ``n`` runs says."""
    return (
        f"Over these {n} runs the rank correlation of test error and test return is {rho:+.2f} "
        f"(p = {p:.2f}, Spearman's test of no correlation). "
        + (
            "That is no evidence that a run with a lower test error plans better. At this "
            "protocol the one-step error on held-out random-action episodes is no detectable "
            "guide to which run earns the higher return. So a method's lead in prediction error "
            "(the study's tables) need not carry over to returns."
            if p > 0.05
            else (
                "Runs with a lower test error earn higher returns: the model's one-step error "
                "predicts its planning here."
                if rho < 0
                else "Runs with a higher test error earn higher returns, the opposite of what a "
                "better model should give."
            )
        )
    )


def group_rho(frame: pd.DataFrame, group_names: dict[str, str]) -> pd.DataFrame:
    """Spearman's rho and p of error against return within each group, over ``frame``'s runs
    (columns ``GROUP_error`` and ``GROUP_return``), rows named by ``group_names``."""
    rows = {}
    for g in group_names:
        rho, p = spearmanr(frame[f"{g}_error"], frame[f"{g}_return"])
        rows[group_names[g]] = {"rho": rho, "p": p}
    return pd.DataFrame(rows).T


def group_list(groups, group_names: dict[str, str]) -> str:
    """ "the group *X*", "the groups *X*; *Y*" or "no group"."""
    if not groups:
        return "no group"
    return ("the group " if len(groups) == 1 else "the groups ") + "; ".join(
        f"*{group_names[g]}*" for g in groups
    )


def linked(rho: pd.DataFrame) -> pd.DataFrame:
    """The groups of :func:`group_rho` where error and return are linked: rho < 0, p < 0.05."""
    return rho[(rho["rho"] < 0) & (rho["p"] < 0.05)]


def group_text(
    ahead, behind, rho: pd.DataFrame, rho_without: pd.DataFrame, group_names, overall_p: float
) -> str:
    """Markdown: in which groups RIA's paired difference of return has one sign against every
    method (``ahead``, ``behind``), and what the per-group correlations say, with and without
    ``tmcl_no_adapt`` (``overall_p``: the p of the correlation over all settings)."""
    neg, neg_without = int((rho["rho"] < 0).sum()), int((rho_without["rho"] < 0).sum())
    same_sign = neg == neg_without == len(group_names)
    link, link_without = linked(rho), linked(rho_without)
    return (
        "Per shared seed (the paired differences of the figure, not the table's means over "
        "all of each method's seeds), RIA's mean difference of return is positive against "
        f"every other method in {group_list(ahead, group_names)}. It is negative against every "
        f"other method in {group_list(behind, group_names)}. Within a group, the "
        f"rank correlation of error and return is negative in {neg} of the {len(group_names)} "
        f"groups, and below 0 at p < 0.05 in {len(link)} ("
        + ", ".join(f"{r['rho']:+.2f}" for _, r in link.iterrows())
        + f"); without `tmcl_no_adapt`, negative in {neg_without}, at p < 0.05 in "
        f"{len(link_without)}. "
        + (
            "So, group by group, runs with the better model tend to plan better here, which "
            "the run's mean error, dominated by the heaviest group, hid"
            + (" (its correlation above shows no link)" if overall_p > 0.05 else "")
            + ". "
            if same_sign
            else "So even group by group the link between model error and return is unclear. "
        )
        + "These are looks after the fact, not tests fixed before the runs: they say where to "
        "look next, and the verdicts above stand as read."
    )


def ria0(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows of the pendulum's ``ria`` seed-0 run (a returns folder also holds HalfCheetah's)."""
    return frame[(frame["env"] == "pendulum") & (frame["method"] == "ria") & (frame["seed"] == 0)]


def episode_twice(pilot: str | Path, returns: str | Path) -> tuple[bool, pd.DataFrame]:
    """One model planned twice: whether the pilot's and the returns table's pendulum ``ria``
    seed-0 runs trained alike up to iteration 4 (their loss logs), and per curve setting the
    pilot's iteration-4 return beside this run's final-evaluation return."""
    pilot_log = ria0(load_losses(pilot))
    run_log = ria0(load_losses(returns)).reset_index(drop=True)
    same = pilot_log.iloc[: len(run_log)].reset_index(drop=True).equals(run_log)
    rows = read_iterations(run_dir_for(pilot, "pendulum", "ria", 0))
    pilot_it4 = {int(k): v for k, v in rows[4]["test_return"]["per_setting"].items()}
    final = ria0(load_setting_returns(returns)).set_index("setting")["test_return"]
    twice = pd.DataFrame(
        {"pilot's episode": pilot_it4, "this run's episode": {k: final[k] for k in pilot_it4}}
    )
    twice["difference"] = twice["pilot's episode"] - twice["this run's episode"]
    return bool(same), twice


def episode_sd(twice: pd.DataFrame) -> float:
    """One episode's return std within a setting, from :func:`episode_twice`'s pairs."""
    return float(twice["difference"].std(ddof=1) / np.sqrt(2))
