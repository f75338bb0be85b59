"""The study's design, as the research record shows it: what is measured, with which knobs,
from which runs.

* :func:`merge_split_ari`: why a measurement on five settings is coarse (the ARI of a clustering
  that merges two settings and splits another is about 0.71, whichever they are);
* :func:`measurement_knobs`: the knobs of the ``study`` preset's ``balanced`` measurement;
* :func:`holm_family`: the comparisons Holm's correction covers;
* :func:`interval_calibration`: how often a 95% interval calls a difference between identical
  methods, Student-t against percentile bootstrap;
* :func:`provenance_lines`: the commits, trees and seeds of every stored study folder;
* :func:`method_switches`: what each method switches on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.metrics import adjusted_rand_score

from ria_core.experiment.report import MEASURED, PAIRS
from ria_core.experiment.results import bootstrap_ci, load_results, null_exclusion_rate, t_interval
from ria_core.method.config import Config
from ria_core.method.methods import METHODS


def merge_split_ari(per_setting: int = 40) -> dict[tuple[int, int], float]:
    """The ARI of three clusterings of five settings (``per_setting`` contexts each) that each
    merge two neighbouring settings and split a third in half, keyed (merged, split)."""
    true_setting = np.repeat(np.arange(5), per_setting)
    index = np.arange(len(true_setting))
    scores = {}
    for merged, split in ((0, 4), (2, 0), (1, 4)):
        clusters = true_setting.copy()
        clusters[true_setting == merged + 1] = merged  # two settings in one cluster...
        clusters[(true_setting == split) & (index % 2 == 0)] = merged + 1  # ...one in two
        scores[(merged, split)] = float(adjusted_rand_score(true_setting, clusters))
    return scores


def measurement_knobs(config: Config | None = None) -> dict[str, object]:
    """The knobs of a preset's measurement, by what they set (the ``study`` preset's by
    default)."""
    cfg = config or Config.for_scale("study")
    return {
        "measurement": cfg.measurement,
        "training settings analysed (values per parameter)": cfg.analysis_grid,
        "episodes per analysed setting": cfg.analysis_episodes,
        "contexts per episode": cfg.analysis_contexts,
        "K-means restarts": cfg.kmeans_restarts,
        "held-out episodes per training setting": cfg.heldout_train_episodes,
        "held-out episodes per test setting": cfg.heldout_test_episodes,
        "torch threads": cfg.threads,
    }


def holm_family() -> list[tuple[str, str, str]]:
    """(method, baseline, measure) of every comparison in the study's Holm family: the pairs the
    paper ranks times the measures of :data:`MEASURED`."""
    return [(p.method, p.baseline, m) for p in PAIRS if p.paper_ranks for m in MEASURED]


def interval_calibration(seeds=(3, 5, 10), trials: int = 2000) -> pd.DataFrame:
    """How often each 95% interval excludes 0 for two identical methods (standard-normal
    per-seed differences), per seed count: it should be 5%."""
    return pd.DataFrame(
        {
            n: {
                "Student t": null_exclusion_rate(t_interval, n, trials=trials),
                "percentile bootstrap": null_exclusion_rate(
                    lambda d: bootstrap_ci(d, n_resamples=2000), n, trials=trials
                ),
            }
            for n in seeds
        }
    ).T.rename_axis("seeds")


def _seed_counts(runs: pd.DataFrame) -> str:
    return ", ".join(f"{m} x{n}" for m, n in runs.groupby("method")["seed"].nunique().items())


def _commits(runs: pd.DataFrame) -> str:
    return ", ".join(c[:10] for c in sorted(runs["commit"].unique()))


def provenance_lines(results: str | Path) -> list[str]:
    """One line per stored study folder under ``results`` (and per family where they differ):
    its runs, commits, whether every tree was clean; the earlier study's code versions."""
    results = Path(results)
    rerun = load_results(results / "study")
    pend = rerun[rerun["env"] == "pendulum"]
    mujoco = rerun[rerun["env"] != "pendulum"]
    lines = [
        f"results/study, pendulum: {len(pend)} runs: {_seed_counts(pend)}",
        f"  commits: {_commits(pend)}; clean tree: {bool(pend['clean'].all())}; measurement: "
        f"{', '.join(sorted(pend['measurement'].unique()))}; training time "
        f"{pend['train_seconds'].sum() / 3600:.1f} hours",
        f"  results/study, HalfCheetah and Cripple HalfCheetah: {len(mujoco)} runs; commits: "
        f"{_commits(mujoco)}; clean tree: {bool(mujoco['clean'].all())}",
    ]
    for folder in ("study_m1", "study_t2"):
        runs = load_results(results / folder)
        lines.append(
            f"  results/{folder}: {len(runs)} runs ("
            + "; ".join(f"{env}: {_seed_counts(sub)}" for env, sub in runs.groupby("env"))
            + f"); commits: {_commits(runs)}; clean tree: {bool(runs['clean'].all())}"
        )
    study = load_results(results / "earlier" / "study")
    study_m1 = load_results(results / "earlier" / "study_m1")
    lines.append(
        f"earlier study: {len(study)} runs in results/earlier/study, {len(study_m1)} in "
        "results/earlier/study_m1"
    )
    for name, frame in (("study", study), ("study_m1", study_m1)):
        versions = frame["code_version"]
        lines.append(
            f"  results/earlier/{name}: preset {', '.join(sorted(frame['scale'].unique()))}; "
            f"{versions.nunique()} code versions, "
            f"{int(versions.str.endswith('+dirty').sum())} of the {len(frame)} runs from a tree "
            "with uncommitted changes"
        )
    for env, runs in study.groupby("env"):
        counts = runs.groupby("method")["seed"].count()
        lines.append(f"  {env}: " + ", ".join(f"{m} x{n}" for m, n in counts.items()))
    return lines


def method_switches() -> pd.DataFrame:
    """What each method of :data:`METHODS` switches on: one row per method."""
    return pd.DataFrame(
        [
            {
                "method": m.name,
                "context z": m.uses_context,
                "relation loss": m.relation,
                "dist loss": m.dist,
                "backward model": m.backward,
                "heads": m.n_heads,
            }
            for m in METHODS.values()
        ]
    ).set_index("method")


def method_descriptions() -> str:
    """Markdown: one line per method of :data:`METHODS`, its description."""
    return "\n".join(f"- `{m.name}`: {m.description}." for m in METHODS.values())
