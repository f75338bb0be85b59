"""Reading HalfCheetah's returns runs (``results/returns``) for the research record, and every
returns verdict in one block.

* :data:`HC_PLANNED`, :func:`hc_owed`: the planned runs and those not stored;
* :func:`hc_models`, :func:`hc_thin`, :func:`hc_order_text`: the order of mean returns beside
  the paper's, what a verdict at 2 seeds rests on, and whether the better model planned best;
* :func:`summary_text`: the pendulum's and HalfCheetah's returns verdicts in one block.
"""

from __future__ import annotations

import pandas as pd

from ria_core import paper
from ria_core.experiment.record_returns import (
    PENDULUM_PLANNED,
    gap_list,
    gaps_split,
    missing_pairs,
    return_order,
    verdict_words,
)
from ria_core.experiment.record_text import name_list

HC_PLANNED: dict[str, int] = {"ria": 3, "cadm": 3, "pets": 3}
"""Seeds per method of HalfCheetah's returns runs (the last lines of ``results/returns.sh``)."""


def hc_owed(seeds: dict[str, list[int]]) -> list[str]:
    """The planned HalfCheetah returns runs (:data:`HC_PLANNED`) not stored, by name."""
    return [
        f"{m} seed {s}"
        for m, n in HC_PLANNED.items()
        for s in range(n)
        if s not in seeds.get(m, [])
    ]


def hc_thin(runs: pd.DataFrame, decided: pd.DataFrame) -> dict[str, list[float]]:
    """RIA's per-seed differences of return behind each decided pair resting on 2 seeds."""
    by_seed = runs.pivot_table(index="seed", columns="method", values="test_return")
    return {
        r["baseline"]: (by_seed["ria"] - by_seed[r["baseline"]]).dropna().tolist()
        for _, r in decided.iterrows()
        if r["n_seeds"] == 2
    }


HC_MODEL_COLUMNS = {
    "test_return": "test return, mean",
    "pred_normalised_test_mean": "test error (normalised), mean",
    "pred_normalised_test_median": "test error (normalised), median",
}


def hc_models(runs: pd.DataFrame) -> pd.DataFrame:
    """Per method, highest mean return first: the mean test return and test errors."""
    order = list(return_order(runs).index)
    return (
        runs.groupby("method")[list(HC_MODEL_COLUMNS)]
        .mean()
        .rename(columns=HC_MODEL_COLUMNS)
        .loc[order]
    )


def hc_order_text(runs: pd.DataFrame, cmp: pd.DataFrame) -> str:
    """Markdown: HalfCheetah's order of mean returns beside the paper's, the decided pairs and
    what a verdict at 2 seeds rests on, and whether the method with the better model planned
    best."""
    models = hc_models(runs)
    order = list(models.index)
    paper_order = hc_paper_order()
    stored_paper = [m for m in paper_order if m in order]
    complete = runs.groupby("method")["seed"].nunique().to_dict() == HC_PLANNED
    ranked = cmp[cmp["paper_ranks"] & (cmp["n_seeds"] > 1)]
    decided = ranked[ranked["verdict"] != "undecided"]
    thin = hc_thin(runs, decided)
    best_mean = str(models["test error (normalised), mean"].idxmin())
    best_median = str(models["test error (normalised), median"].idxmin())
    n_seeds = runs.groupby("method")["seed"].nunique()
    not_run = [m for m in HC_PLANNED if m not in order]
    so_far = "" if complete else " so far"
    verdicts = (
        f"Of the {len(ranked)} ranked pairs with an interval, "
        + (
            f"{len(decided)} "
            + ("is" if len(decided) == 1 else "are")
            + f" decided{so_far} ("
            + ", ".join(f"ria − {r['baseline']}: {r['verdict']}" for _, r in decided.iterrows())
            + ")"
            if len(decided)
            else f"none is decided{so_far}"
        )
        + ". "
        + "".join(
            f"ria − {b} is decided at 2 seeds, from differences of "
            + " and ".join(f"{d:+.0f}" for d in thin[b])
            + ". The interval is narrow, even at the 12.7 or 25.5 standard errors of 2 "
            "seeds, because the two differences happen to lie close together. Its "
            "95% rests wholly on the differences being normal, which two values cannot "
            "check; a third seed is the test of it. "
            for b in thin
        )
        if len(ranked)
        else "No ranked pair has two shared seeds yet, so none has an interval. "
    )
    return (
        "Mean test return here, highest first ("
        + ", ".join(f"`{m}` {n_seeds[m]} seed" + ("s" if n_seeds[m] > 1 else "") for m in order)
        + ("; not run yet: " + ", ".join(f"`{m}`" for m in not_run) if not_run else "")
        + "): "
        + " > ".join(f"`{m}`" for m in order)
        + "; the paper's: "
        + " > ".join(f"`{m}`" for m in paper_order)
        + (". Over the methods stored, the" if not_run else ". The")
        + (" two orders agree. " if order == stored_paper else " two orders differ. ")
        + verdicts
        + f"The lowest mean test error is `{best_mean}`'s, the lowest median "
        + ("too" if best_median == best_mean else f"`{best_median}`'s")
        + f", and the highest mean return `{order[0]}`'s: "
        + (
            "the method with the better model planned best"
            if best_mean == best_median == order[0]
            else "the method with the better model did not plan best"
        )
        + (
            ", with one seed for "
            + name_list([m for m in order if n_seeds[m] == 1])
            + ": an anecdote, not a finding. "
            if n_seeds.min() == 1
            else f", at {n_seeds.min()} or more seeds per method. "
        )
        + "(The table's figures are means over each method's seeds. HalfCheetah's mean error "
        "rests on its light test settings, as the record's MuJoCo page measured, so the median "
        "is the steadier of the two.)"
    )


def hc_paper_order() -> list[str]:
    """The methods of :data:`HC_PLANNED` by their return in the paper's Table 1, highest first."""
    returns = {m: paper.TEST_RETURNS["halfcheetah"][paper.METHOD_NAMES[m]] for m in HC_PLANNED}
    return sorted(returns, key=returns.get, reverse=True)


def summary_text(
    runs: pd.DataFrame, cmp: pd.DataFrame, gaps: pd.DataFrame, hc_runs: pd.DataFrame, hc_cmp
) -> str:
    """Markdown: every returns verdict in one block, the pendulum's then HalfCheetah's."""
    seeds = runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
    complete = runs.groupby("method")["seed"].nunique().to_dict() == PENDULUM_PLANNED
    missing = missing_pairs(runs)
    excluded, _ = gaps_split(gaps)
    order = return_order(runs)
    rank = list(order.index).index("ria") + 1
    hc_seeds = hc_runs.groupby("method")["seed"].apply(lambda s: sorted(s.astype(int)))
    lines = [
        ("All the pendulum runs: " if complete else "Pendulum runs stored so far: ")
        + "; ".join(f"{m}: {len(s)} seeds" for m, s in seeds.items())
        + ".",
        *(f"- RIA − {r['baseline']}: " + verdict_words(r) + "." for _, r in cmp.iterrows()),
    ]
    return (
        "\n".join(lines)
        + ("\n\nNot yet stored: " + ", ".join(missing) + "." if missing else "")
        + "\n\nOf the paper's own gaps, the corrected intervals exclude "
        + gap_list(gaps, excluded)
        + f"; `ria`'s mean return ranks {rank} of {len(order)} here."
        + "\n\nHalfCheetah returns runs (the returns table, apart from the study): "
        + f"{len(hc_runs)} of the {sum(HC_PLANNED.values())} planned runs are stored"
        + (
            " ("
            + ", ".join(f"`{m}` {len(s)}" for m, s in hc_seeds.items())
            + " seeds); mean return, highest first: "
            + " > ".join(f"`{m}`" for m in return_order(hc_runs).index)
            + " (the paper: "
            + " > ".join(f"`{m}`" for m in hc_paper_order())
            + ")"
            if len(hc_runs)
            else ""
        )
        + "".join(f"; RIA − {r['baseline']}: " + verdict_words(r) for _, r in hc_cmp.iterrows())
        + "."
    )
