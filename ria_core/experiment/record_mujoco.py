"""Reading the MuJoCo families (HalfCheetah, Cripple HalfCheetah) for the research record.

* :func:`family_reading`: one family of the re-run read as the pendulum's (measures, ranked
  comparisons, robustness, float-rounding drift, the ablation stored) in a
  :class:`FamilyReading`; :func:`drift_line` says its drift in words;
* :func:`context_facts` and :func:`context_text`: what the families show beyond the verdicts
  (how often contexts name their setting, where HalfCheetah's test error comes from);
* :func:`test_transition_lines`, :func:`earlier_ari_lines`: the earlier study's families;
* :func:`mujoco_changes`, :func:`pooled_reading`, :func:`changes_text`: the earlier study's
  verdicts beside the re-run's;
* :func:`family_line` and :func:`summary_text`: the families in one line each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ria_core.envs import get_family
from ria_core.experiment.evaluation import pick_settings
from ria_core.experiment.record_ablations import ABLATION_PAIRS
from ria_core.experiment.record_earlier import SAME_MEASURE, SHARED_NAMES
from ria_core.experiment.record_rerun import drift_against_spread, ranked_pairs
from ria_core.experiment.record_text import pair_list, raw_reading
from ria_core.experiment.report import (
    MEASURED,
    MEASURED_NAMES,
    PAIRS,
    measured_comparisons,
    measured_table,
    paired_comparisons,
)
from ria_core.experiment.results import load_estimates, load_results, load_setting_errors
from ria_core.experiment.robustness import load_robustness, rerun_drift
from ria_core.method.config import Config


@dataclass
class FamilyReading:
    """One MuJoCo family of the re-run, read as the pendulum's."""

    env: str
    table: pd.DataFrame
    """The measures per method, mean ± std over seeds (:func:`measured_table`)."""
    answer: pd.DataFrame
    """The ranked pairs whose two methods are stored, Holm-corrected within the family."""
    robust: pd.DataFrame
    """The verdicts under every reading (:func:`load_robustness`)."""
    drift: pd.DataFrame | None
    """:func:`drift_against_spread` of the family's two-thread reruns (None if none stored)."""
    n_reruns: int
    ablations: pd.DataFrame = field(default_factory=pd.DataFrame)
    """The ablation pairs stored (the symmetric head), Holm within their own family."""


def family_reading(folder: str | Path, rerun_folder: str | Path, env: str) -> FamilyReading:
    """Read family ``env`` of the re-run in ``folder`` (reruns in ``rerun_folder``)."""
    runs = load_results(folder).query("env == @env")
    estimates = load_estimates(folder).query("env == @env")
    methods = set(estimates["method"])
    answer = measured_comparisons(estimates, runs, env, pairs=ranked_pairs(methods))
    drift = rerun_drift(folder, rerun_folder)
    drift = drift[drift["env"] == env]
    abl = tuple(p for p in ABLATION_PAIRS if {p.method, p.baseline} <= methods)
    return FamilyReading(
        env=env,
        table=measured_table(estimates, env),
        answer=answer,
        robust=load_robustness(folder, env),
        drift=None if drift.empty else drift_against_spread(drift, estimates),
        n_reruns=len(drift) // len(MEASURED),
        ablations=measured_comparisons(estimates, runs, env, pairs=abl) if abl else pd.DataFrame(),
    )


def drift_line(reading: FamilyReading) -> str:
    """Markdown: a family's reruns' median |drift| against the seed-to-seed std, per measure."""
    ratio = reading.drift["median / std"]
    return (
        f"{reading.env}, {reading.n_reruns} reruns on two threads: median |drift| / "
        "seed-to-seed std, " + "; ".join(f"{name}: {r:.2g}" for name, r in ratio.items()) + "."
    )


LIGHT_MASS = 1.0
"""HalfCheetah's test settings below this mass are the light ones (0.2-0.5), the others heavy."""

CEILING = 0.97
"""A Cripple HalfCheetah run whose training-settings kNN accuracy is below this merges settings."""


def context_facts(folder: str | Path) -> dict:
    """What the MuJoCo families of the re-run in ``folder`` show beyond the verdicts: the kNN
    accuracies beside chance (``knn``), HalfCheetah's test-error sources (``hc_sources``: per
    method the mean and median normalised error, the smallest mean error of a light test
    setting over the largest of a heavy one, and the smallest std over seeds of a light
    setting's error beside the largest of a heavy one's), and the Cripple HalfCheetah runs
    below the ceiling (``cr_misses``) and at it (``cr_rest``)."""
    runs = load_results(folder).query("env != 'pendulum'")
    est = load_estimates(folder).query("env != 'pendulum'")
    chance = runs.groupby("env")[["chance_train", "chance_test"]].mean()
    knn = est.groupby(["env", "method"])[["knn_train", "knn_test"]].mean()
    errors = load_setting_errors(folder).query("env == 'halfcheetah' and split == 'test'")
    settings = get_family("halfcheetah").settings("test")
    errors = errors.assign(light=errors["setting"].map(lambda i: settings[i]["mass"] < LIGHT_MASS))
    per = errors.groupby(["method", "setting", "light"])["normalised"].agg(["mean", "std"])
    per = per.reset_index()
    light, heavy = per[per["light"]].groupby("method"), per[~per["light"]].groupby("method")
    hc_sources = pd.DataFrame(
        {
            "test error, mean": est.query("env == 'halfcheetah'")
            .groupby("method")["pred_error_norm_test"]
            .mean(),
            "test error, median": runs.query("env == 'halfcheetah'")
            .groupby("method")["pred_normalised_test_median"]
            .mean(),
            "light min / heavy max": light["mean"].min() / heavy["mean"].max(),
            "light min std": light["std"].min(),
            "heavy max std": heavy["std"].max(),
        }
    )
    cr = est[est["env"] == "cripple_halfcheetah"]
    return {
        "knn": knn,
        "chance": chance,
        "hc_sources": hc_sources,
        "hc_masses": {settings[i]["mass"] for i in errors["setting"]},
        "cr_misses": cr[cr["knn_train"] < CEILING],
        "cr_rest": cr[cr["knn_train"] >= CEILING],
    }


def knn_view(facts: dict) -> pd.DataFrame:
    """The kNN accuracies of :func:`context_facts` per family and method, beside chance."""
    chance = facts["chance"].rename(columns=lambda c: c.replace("_", " "))
    return facts["knn"].join(chance, on="env")


def context_text(facts: dict, pendulum_knn_train_min: float) -> str:
    """Markdown: three bullets on what :func:`context_facts` shows (``pendulum_knn_train_min``:
    the lowest method mean of the pendulum's training-settings kNN accuracy, for contrast)."""
    cr, hc = facts["knn"].loc["cripple_halfcheetah"], facts["knn"].loc["halfcheetah"]
    cr_chance = facts["chance"].loc["cripple_halfcheetah", "chance_test"]
    hcc = facts["chance"].loc["halfcheetah"]
    src = facts["hc_sources"]
    median, mean, ratio = (
        src["test error, median"],
        src["test error, mean"],
        src["light min / heavy max"],
    )
    misses = facts["cr_misses"]
    return (
        "- On **Cripple HalfCheetah** the contexts of every run name the four training "
        "settings (which joint is crippled) all but perfectly (kNN accuracy "
        f"{facts['cr_rest']['knn_train'].min():.3f} or more)"
        + "".join(
            f", but for `{r['method']}` seed {int(r['seed'])} ({r['knn_train']:.3f}, its "
            f"training-settings ARI {r['ari_train']:.2f}: it merges settings)"
            for _, r in misses.iterrows()
        )
        + ". No method names the two test settings (joints never crippled in training) "
        f"better than guessing: {cr['knn_test'].min():.2f} to {cr['knn_test'].max():.2f}, "
        f"against a chance of {cr_chance:.2f}. Neither split leaves room to rank the methods "
        "by their contexts: on the one the runs are at the ceiling"
        + (" (all but that one)" if len(misses) else "")
        + ", on the other at or below chance."
        "\n- On **HalfCheetah** every method names its setting more often than chance on both "
        f"splits ({hc['knn_train'].min():.3f} or more on the training settings, chance "
        f"{hcc['chance_train']:.3f}; {hc['knn_test'].min():.3f} or more on the test settings, "
        f"chance {hcc['chance_test']:.3f}). But it does so far less often than on the pendulum, "
        f"where every method's training-settings accuracy is {pendulum_knn_train_min:.3f} or "
        "more."
        "\n- HalfCheetah's mean test error rests on its light test settings. For every method, "
        "the mean error (over seeds) of each light setting is at least "
        f"{int(ratio.min())} times the largest of a heavy setting's (`{ratio.idxmin()}`; "
        f"the others over {int(ratio.drop(ratio.idxmin()).min() // 100 * 100)} times). "
        "Each light setting's spread over seeds exceeds every heavy one's. The median "
        f"one-step error is {median.min():.3f} to {median.max():.3f} across the methods, "
        f"where the means run from {mean.min():.3g} to {mean.max():.3g}. "
        f"`{mean.idxmin()}`'s mean is the lowest by far ({mean.min():.3g}, against "
        f"{mean.drop(mean.idxmin()).min():.3g} next), though its median is "
        + ("the highest" if median.idxmax() == mean.idxmin() else "not the lowest")
        + ". Over three seeds, with the others' errors spread this wide, that gap decides "
        "nothing (the table of comparisons above)."
    )


def test_transition_lines(study: pd.DataFrame, envs) -> list[str]:
    """Per family of the earlier study: the test settings its held-out test transitions came
    from, the training range, and the smallest test / train error ratio of its runs."""
    lines = []
    for env in envs:
        fam, cfg = get_family(env), Config.for_scale("study", env=env)
        n_episodes = -(-cfg.eval_transitions // fam.episode_length)  # ceil
        ids = pick_settings(cfg, "test")[:n_episodes]
        sub = study[study["env"] == env]
        ratio = (sub["pred_error_test"] / sub["pred_error_train"]).min()
        lines.append(
            f"{env}: test transitions from settings {[fam.settings('test')[i] for i in ids]}; "
            f"training range {fam.settings('train')[0]} ... {fam.settings('train')[-1]}; "
            f"test / train error at least {ratio:.0f}x"
        )
    return lines


def earlier_ari_lines(study: pd.DataFrame, envs) -> list[str]:
    """Per family of the earlier study, the range of its runs' training- and test-settings ARI;
    then the lowest training-settings ARI of ``ria`` on the pendulum."""
    lines = []
    for env in envs:
        sub = study[study["env"] == env]
        lines.append(
            f"{env}: training-settings ARI {sub['cluster_train_ari'].min():.3f} to "
            f"{sub['cluster_train_ari'].max():.3f}, test-settings ARI "
            f"{sub['cluster_test_ari'].min():.3f} to {sub['cluster_test_ari'].max():.3f} "
            f"({len(sub)} runs)"
        )
    ria = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
    lines.append(
        f"pendulum, ria: training-settings ARI at least {ria['cluster_train_ari'].min():.3f}"
    )
    return lines


def central_line(family_comparisons: dict[str, pd.DataFrame]) -> str:
    """The earlier study's ``ria`` - ``no_intervention`` verdicts over its MuJoCo families."""
    central = pd.concat(
        [
            t[(t["method"] == "ria") & (t["baseline"] == "no_intervention")]
            for t in family_comparisons.values()
        ]
    )
    counts = central["verdict"].value_counts()
    return (
        f"ria vs no_intervention on these families ({int(central['n_seeds'].max())} seeds at "
        "most): " + ", ".join(f"{v}: {n}" for v, n in counts.items()) + f" of {len(central)} "
        "comparisons"
    )


def mujoco_changes(
    family_comparisons: dict[str, pd.DataFrame], answers: dict[str, pd.DataFrame]
) -> pd.DataFrame:
    """Per family, pair and shared measure: the earlier study's raw verdict and seeds ("—", 0
    where it has no such pair) beside the re-run's raw and Holm-corrected verdicts."""
    rows = []
    for env, answer in answers.items():
        old = family_comparisons.get(env, pd.DataFrame(columns=["method", "baseline"]))
        old = old[old["method"] == "ria"].set_index(["baseline", "metric"])
        new = answer.set_index(["baseline", "metric"])
        for b in dict.fromkeys(answer["baseline"]):
            for m_old, m_new in SAME_MEASURE.items():
                rows.append(
                    {
                        "family": env,
                        "pair": f"ria − {b}",
                        "measure": SHARED_NAMES[m_new],
                        "earlier seeds": int(old["n_seeds"].get((b, m_old), 0)),
                        "earlier study (raw)": old["verdict"].get((b, m_old), "—"),
                        "re-run (raw)": new.loc[(b, m_new), "verdict_raw"],
                        "re-run": new.loc[(b, m_new), "verdict"],
                    }
                )
    return pd.DataFrame(rows).set_index(["family", "pair", "measure"])


def changed_rows(changes: pd.DataFrame):
    """Of :func:`mujoco_changes`: (the rows both studies give, those whose verdict changed after
    the re-run's correction, those that changed read raw against raw)."""
    both = changes[changes["earlier study (raw)"] != "—"]
    return (
        both,
        both[both["earlier study (raw)"] != both["re-run"]],
        both[both["earlier study (raw)"] != both["re-run (raw)"]],
    )


def changes_line(changes: pd.DataFrame, answers: dict[str, pd.DataFrame]) -> str:
    """How many of the verdicts both studies give differ, and what has no counterpart."""
    both, changed, changed_raw = changed_rows(changes)
    knn_rows = sum(int(t["metric"].str.startswith("knn").sum()) for t in answers.values())
    one_seed = int((both["earlier seeds"] < 2).sum())
    return (
        f"{len(changed)} of the {len(both)} verdicts both studies give differ after the "
        f"re-run's correction, {len(changed_raw)} read raw against raw ({one_seed} of the "
        "earlier ones rest on a single shared seed, undecided by construction; every earlier "
        f"one is {', '.join(sorted(set(both['earlier study (raw)'])))}); "
        f"{len(changes) - len(both)} rows have no earlier pair, and the re-run's {knn_rows} kNN "
        "comparisons on these families have no earlier measure"
    )


def pooled_reading(folder: str | Path, env: str = "halfcheetah") -> pd.DataFrame:
    """``ria`` - ``no_intervention`` on the pooled ARI (a measure the re-run's verdicts leave
    out) in the re-run, read raw as the earlier study was."""
    return paired_comparisons(
        load_estimates(folder),
        env,
        pairs=PAIRS[:1],
        metrics={"ari_both": ("ari_both", True)},
        correction="none",
    )


def changes_text(changes: pd.DataFrame, pooled_old: pd.Series, pooled_new: pd.Series) -> str:
    """Markdown: the verdicts that differ when both studies are read raw, and the earlier
    study's one decided verdict (``pooled_old``) beside the re-run's (``pooled_new``)."""
    _, _, changed_raw = changed_rows(changes)
    return (
        "The verdicts that differ when both studies are read raw: "
        + (
            "; ".join(
                f"{env}, {pair} on *{measure}*: earlier *{r['earlier study (raw)']}*, "
                f"re-run *{r['re-run (raw)']}* raw and *{r['re-run']}* corrected"
                for (env, pair, measure), r in changed_raw.iterrows()
            )
            if len(changed_raw)
            else "none"
        )
        + ". The earlier study's one decided verdict on these families' ranked pairs "
        "(read raw, as the book read it then) was on a measure the re-run's verdicts leave "
        "out, the ARI of the training and test settings pooled: `ria` below "
        f"`no_intervention` on HalfCheetah, {raw_reading(pooled_old).rsplit(', ', 1)[0]}. Read "
        f"the same raw way, the re-run gives {raw_reading(pooled_new)}."
    )


def family_line(reading: FamilyReading, seeds: dict[str, int]) -> str:
    """One summary line on a family of the re-run: its seeds and corrected verdicts."""
    table = pd.concat([reading.answer, reading.ablations])
    decided = table[table["verdict"] != "undecided"]
    seed_text = ", ".join(f"`{m}` {n}" for m, n in seeds.items())
    what = (
        "none is decided"
        if decided.empty
        else f"{len(decided)} decided (" + pair_list(decided, table, MEASURED_NAMES) + ")"
    )
    ranked = int(table["paper_ranks"].sum())
    return (
        f"{reading.env} (seeds: {seed_text}): of its {len(table)} comparisons ({ranked} of pairs "
        f"the paper ranks, {len(table) - ranked} of the ablation), {what}"
    )


def summary_text(
    readings: dict[str, FamilyReading],
    seeds: dict[str, dict[str, int]],
    planned: int,
    changes: pd.DataFrame,
    pooled_verdict: str | None,
) -> str:
    """Markdown: the MuJoCo families of the re-run in one bullet (``planned``: runs planned per
    family; ``pooled_verdict``: the re-run's raw verdict on the earlier study's one decided
    MuJoCo comparison)."""
    stored = {env: sum(s.values()) for env, s in seeds.items()}
    complete = all(n == planned for n in stored.values())
    _, changed, changed_raw = changed_rows(changes)
    return (
        "- On the two MuJoCo families the re-run "
        + (
            f"holds every planned run ({planned} per family)"
            if complete
            else "holds "
            + " and ".join(f"{n} (on {env})" for env, n in stored.items())
            + f" of its {planned} planned runs per family"
        )
        + ". Read as the pendulum's, after Holm's correction within each family: "
        + "; ".join(family_line(r, seeds[env]) for env, r in readings.items())
        + f". Of the earlier study's verdicts on the measures both read, {len(changed)} "
        f"changed after the re-run's correction ({len(changed_raw)} read raw against raw)"
        + (
            ". Its one decided verdict on these families, `ria` below `no_intervention` on "
            "HalfCheetah's pooled ARI (a measure the re-run's verdicts leave out), is "
            f"{pooled_verdict} in the re-run, read the same raw way"
            if pooled_verdict is not None
            else ""
        )
        + "."
    )
