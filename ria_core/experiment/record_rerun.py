"""Reading the study's re-run (``results/study``) for the research record.

The re-run trains every method at the ``study`` preset at one commit and measures it the
``balanced`` way (:attr:`ria_core.method.config.Config.measurement`). This module loads what the
record notebooks read of it and computes the tables they show beside the verdicts:

* :func:`load_rerun`: one family's runs, run estimates, the comparisons the paper ranks and
  the robustness table, in one :class:`Rerun`;
* :func:`in_short`: the paragraph that sums up the pendulum's verdicts; :func:`holdings_text`
  and :func:`pendulum_runs_text`: what the re-run holds, per family and method;
* :func:`beside_table`, :func:`converged_counts`, :func:`setting_errors_table`,
  :func:`cadm_gap`: the pendulum's tables beside the verdicts;
* :func:`drift_against_spread`, :func:`rerun_pairs`: the float-rounding repeat against the
  spread between seeds;
* :data:`SETTING_SETS`, :func:`setting_set_scores`, :func:`setting_set_table`: the stored
  contexts re-scored on smaller sets of the training settings;
* :func:`mean_curve`: one measure's learning curve, the mean over seeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ria_core.analysis.clustering import context_measures
from ria_core.analysis.contexts import load_contexts
from ria_core.envs import get_family
from ria_core.experiment.report import (
    MEASURED,
    MEASURED_NAMES,
    PAIRS,
    measured_comparisons,
)
from ria_core.experiment.results import (
    load_curves,
    load_estimates,
    load_results,
    load_setting_errors,
)
from ria_core.experiment.robustness import load_robustness
from ria_core.experiment.run_folder import CONTEXTS, read_config, run_dir_for
from ria_core.method.methods import METHODS

CORE = ("ria", "no_intervention", "cadm", "tmcl")
"""The four methods the paper ranks on the pendulum: RIA and the three it is ranked above."""

MUJOCO_PLAN: dict[str, int] = {
    "ria": 5,
    "no_intervention": 5,
    "cadm": 5,
    "ria_symmetric": 3,
    "tmcl": 3,
}
"""Seeds per method of the MuJoCo families in the last lines of ``results/study.sh``."""

MUJOCO_FAMILIES = ("halfcheetah", "cripple_halfcheetah")


@dataclass
class Rerun:
    """What the record reads of one family of the re-run."""

    runs: pd.DataFrame
    """The family's rows of :func:`load_results` (final-step metrics, provenance)."""
    estimates: pd.DataFrame
    """The family's run estimates (:func:`load_estimates`: the mean of the last curve points)."""
    answer: pd.DataFrame
    """The comparisons of the pairs the paper ranks whose two methods are stored, Holm-corrected
    within the family (:func:`measured_comparisons`)."""
    robust: pd.DataFrame
    """The verdicts under every reading (:func:`load_robustness`)."""


def ranked_pairs(methods) -> tuple:
    """The pairs of :data:`PAIRS` the paper ranks whose two methods are both in ``methods``."""
    methods = set(methods)
    return tuple(p for p in PAIRS if p.paper_ranks and {p.method, p.baseline} <= methods)


def load_rerun(folder: str | Path, env: str = "pendulum") -> Rerun:
    """Load one family of the re-run stored in ``folder`` (``results/study``)."""
    runs = load_results(folder)
    runs = runs[runs["env"] == env]
    estimates = load_estimates(folder)
    estimates = estimates[estimates["env"] == env]
    answer = measured_comparisons(
        estimates, runs, env, pairs=ranked_pairs(estimates["method"].unique())
    )
    return Rerun(runs, estimates, answer, load_robustness(folder, env))


def in_short(answer: pd.DataFrame, runs: pd.DataFrame) -> str:
    """Markdown: the pendulum's verdicts in one paragraph, with the kNN lead over
    ``no_intervention`` in points of accuracy (``answer``: the re-run's comparisons; ``runs``:
    its pendulum runs, for the chance levels). The verdicts it states are asserted where it is
    shown."""
    lead = answer.set_index(["baseline", "metric"])["mean_diff"]
    chance = runs[["chance_train", "chance_test"]].mean()
    return (
        "**In short**, read by rules fixed before its runs: **the intervention's lead shows on "
        "the primary measure**. `ria`'s contexts name their setting more often than "
        f"`no_intervention`'s, by {100 * lead['no_intervention', 'knn_train']:.1f} points of "
        "accuracy on the nine training settings and by "
        f"{100 * lead['no_intervention', 'knn_test']:.1f} on the sixteen unseen test settings "
        f"(chance: {chance['chance_train']:.0%} and {chance['chance_test']:.0%}). On the test "
        "settings that lead holds under every other reading. On the training settings it does "
        "not hold at the final step alone. It does not show on the ARI, nor on the test "
        "prediction error. **Against TMCL the paper's ranking holds on all four clustering "
        "measures** (two of them fragile), not on the error. **Against CaDM nothing on the "
        "clustering is shown, and the paper's ranking is reversed on the test prediction "
        "error**: CaDM predicts the unseen settings better than `ria` on the estimator fixed "
        "before the runs, though not at the final step alone."
    )


def seeds_per_method(runs: pd.DataFrame) -> dict[str, int]:
    """Seeds stored per method of ``runs``, in :data:`METHODS` order."""
    seeds = runs.groupby("method")["seed"].nunique()
    return {m: int(seeds[m]) for m in METHODS if m in seeds.index}


def pendulum_runs_text(runs: pd.DataFrame) -> str:
    """Markdown: how many methods and runs the re-run holds on the pendulum, and the seeds of
    each (the core four named, the others counted)."""
    seeds = seeds_per_method(runs)
    core = {m: n for m, n in seeds.items() if m in CORE}
    rest = {m: n for m, n in seeds.items() if m not in CORE}
    by_count: dict[int, list[str]] = {}
    for m, n in rest.items():
        by_count.setdefault(n, []).append(f"`{m}`")
    core_counts = sorted(set(core.values()))
    return (
        f"The re-run's pendulum runs: {len(seeds)} methods, {sum(seeds.values())} runs. "
        + (
            f"The paper's four, `ria`, `no_intervention`, CaDM and TMCL, have {core_counts[0]} "
            "seeds each"
            if len(core_counts) == 1
            else "The paper's four: " + ", ".join(f"`{m}` {n}" for m, n in core.items())
        )
        + "; "
        + "; ".join(f"{', '.join(names)} have {n} each" for n, names in sorted(by_count.items()))
        + "."
    )


def mujoco_seeds(folder: str | Path) -> dict[str, dict[str, int]]:
    """Seeds stored per method of each MuJoCo family of the re-run in ``folder``."""
    runs = load_results(folder).query("env != 'pendulum'")
    return {
        env: runs[runs["env"] == env].groupby("method")["seed"].nunique().to_dict()
        for env in MUJOCO_FAMILIES
    }


def holdings_text(seeds: dict[str, dict[str, int]], mujoco_link: str, earlier_link: str) -> str:
    """Markdown: what the re-run holds beside the pendulum, against :data:`MUJOCO_PLAN`
    (``seeds``: :func:`mujoco_seeds`; the links: where the MuJoCo families and the earlier
    study are read)."""
    stored = "; ".join(
        f"{env}: " + ", ".join(f"`{m}` {s.get(m, 0)}" for m in MUJOCO_PLAN)
        for env, s in seeds.items()
    )
    planned = ", ".join(f"`{m}` {n}" for m, n in MUJOCO_PLAN.items())
    complete = all(s == MUJOCO_PLAN for s in seeds.values())
    return (
        "The re-run holds every pendulum method (the core four at 10 seeds, the ablations, the "
        "oracle and PETS at 5, and beside them the M = 1 pair at 10). For each of the two "
        f"MuJoCo families the last lines of `results/study.sh` plan, in seeds, {planned} "
        f"({sum(MUJOCO_PLAN.values())} runs); "
        + (
            f"all of them are stored ({stored}), read in {mujoco_link}."
            if complete
            else f"stored so far: {stored}. {mujoco_link} reads what is stored; until the rest "
            f"is, {earlier_link} is the fuller account of those families."
        )
    )


BESIDE_COLUMNS = {
    "cluster_train_ari_min": "ARI train, near-tie min",
    "cluster_train_ari_max": "ARI train, near-tie max",
    "pred_normalised_test_mean": "test error (norm.), mean",
    "pred_normalised_test_median": "test error (norm.), median",
}


def beside_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per method (mean over seeds, at the final step): the ARI's range over K-means solutions
    within 2% of the best inertia, and the normalised test error's mean beside its median."""
    return (
        runs.groupby("method")[list(BESIDE_COLUMNS)]
        .mean()
        .reindex([m for m in METHODS if m in set(runs["method"])])
        .rename(columns=BESIDE_COLUMNS)
    )


def converged_counts(estimates: pd.DataFrame) -> dict[str, int]:
    """Per measure of :data:`MEASURED`, how many runs of ``estimates`` converged on it."""
    return {m: int(estimates[f"converged_{column}"].sum()) for m, (column, _) in MEASURED.items()}


def setting_errors_table(folder: str | Path, env: str = "pendulum") -> pd.DataFrame:
    """The normalised one-step test error per test setting (rows, named by their parameters)
    and method (columns), the mean over seeds."""
    errors = load_setting_errors(folder)
    errors = errors[(errors["env"] == env) & (errors["split"] == "test")]
    table = errors.pivot_table(index="setting", columns="method", values="normalised")
    settings = get_family(env).settings("test")
    table.index = [", ".join(f"{k} {v:g}" for k, v in settings[i].items()) for i in table.index]
    return table


def cadm_gap(per_setting: pd.DataFrame) -> dict:
    """Where CaDM's lower test error comes from (``per_setting``: :func:`setting_errors_table`):
    the settings where it is below ``ria``'s, the median ratio, the two settings of ``ria``'s
    largest errors and their share of the summed gap ``ria`` - CaDM."""
    gap = per_setting["ria"] - per_setting["cadm"]
    extreme = list(per_setting["ria"].nlargest(2).index)
    return {
        "lower": int((per_setting["cadm"] < per_setting["ria"]).sum()),
        "median_ratio": float((per_setting["cadm"] / per_setting["ria"]).median()),
        "extreme": extreme,
        "extreme_share": float(gap[extreme].sum() / gap.sum()),
    }


def drift_against_spread(drift: pd.DataFrame, estimates: pd.DataFrame) -> pd.DataFrame:
    """Per measure (rows, named), the median and largest |drift| of the reruns in ``drift``
    (:func:`ria_core.experiment.robustness.rerun_drift`), the spread between seeds of the rerun
    methods in ``estimates`` (their stds, ddof=1, averaged) and the median's ratio to it."""
    central = estimates[estimates["method"].isin(set(drift["method"]))]
    table = pd.DataFrame(
        {
            MEASURED_NAMES[m]: {
                "median |drift|": drift.loc[drift["metric"] == m, "drift"].abs().median(),
                "largest |drift|": drift.loc[drift["metric"] == m, "drift"].abs().max(),
                "seed-to-seed std": central.groupby("method")[column].std(ddof=1).mean(),
            }
            for m, (column, _) in MEASURED.items()
        }
    ).T
    table["median / std"] = table["median |drift|"] / table["seed-to-seed std"]
    return table


def run_threads(folder: str | Path, run: pd.Series) -> int:
    """The thread count a stored run's ``config.json`` records."""
    return read_config(run_dir_for(folder, run["env"], run["method"], run["seed"])).threads


def rerun_pairs(rerun_folder: str | Path, folder: str | Path, runs: pd.DataFrame) -> pd.DataFrame:
    """Each rerun of ``rerun_folder`` beside its original of ``runs`` (stored in ``folder``):
    the columns of both (the rerun's with ``_rerun``) and the thread count of each."""
    pairs = load_results(rerun_folder).merge(
        runs, on=["env", "method", "seed"], suffixes=("_rerun", "")
    )
    pairs["threads_rerun"] = [run_threads(rerun_folder, r) for _, r in pairs.iterrows()]
    pairs["threads"] = [run_threads(folder, r) for _, r in pairs.iterrows()]
    return pairs


SETTING_SETS = {
    "all nine (the study's)": lambda mass, length: np.ones_like(mass, dtype=bool),
    "three masses at length 1": lambda mass, length: length == 1,
    "three lengths at mass 1": lambda mass, length: mass == 1,
    "the four corners": lambda mass, length: (mass != 1) & (length != 1),
    "the diagonal: (0.75, 0.75), (1, 1), (1.25, 1.25)": lambda mass, length: mass == length,
    "two opposite corners: (0.75, 0.75), (1.25, 1.25)": lambda mass, length: (
        (mass == length) & (mass != 1)
    ),
}
"""Sets of the pendulum's nine training settings (a mask from their mass and length)."""


def setting_set_scores(folder: str | Path, seeds, method: str = "ria") -> pd.DataFrame:
    """The stored final-step contexts of ``method``'s pendulum runs re-scored on each set of
    :data:`SETTING_SETS` by the study's measure (K-means best of 50 restarts with the analysis'
    K-means seed 0, and the kNN accuracy): one row per set and seed."""
    rows = []
    for seed in seeds:
        contexts = load_contexts(run_dir_for(folder, "pendulum", method, int(seed)) / CONTEXTS)
        train = contexts.subset(~contexts.is_test)
        mass, length = train.setting_values("mass"), train.setting_values("length")
        for name, pick in SETTING_SETS.items():
            sub = train.subset(pick(mass, length))
            # seed 0: the K-means seed of the study's analysis (`analyse_run`), so the first set
            # reproduces the stored scores
            scores = context_measures(sub.Z, sub.labels, sub.traj_ids, restarts=50, seed=0)
            rows.append(
                {
                    "settings": name,
                    "seed": int(seed),
                    "n": len(sub.names),
                    "ari": scores["ari"],
                    "knn": scores["knn_accuracy"],
                }
            )
    return pd.DataFrame(rows)


def setting_set_table(scores: pd.DataFrame) -> pd.DataFrame:
    """:func:`setting_set_scores` per set: its size, the mean and std of the ARI over seeds and
    the mean kNN accuracy."""
    return (
        scores.groupby("settings", sort=False)
        .agg(
            settings_n=("n", "first"),
            ari=("ari", "mean"),
            ari_std=("ari", "std"),
            knn=("knn", "mean"),
        )
        .rename(
            columns={
                "settings_n": "settings clustered",
                "ari": "ARI (mean over seeds)",
                "ari_std": "ARI std",
                "knn": "kNN accuracy",
            }
        )
    )


def mean_curve(
    folder: str | Path, method: str, column: str = "ari_train", env: str = "pendulum"
) -> pd.Series:
    """One measure of ``method``'s learning curves in ``folder``, the mean over seeds, indexed by
    gradient steps."""
    curves = load_curves(folder)
    curves = curves[(curves["env"] == env) & (curves["method"] == method)]
    return curves.groupby("steps")[column].mean()
