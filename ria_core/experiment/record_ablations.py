"""The ablations of the research record: what each switch of the method does.

* :data:`ABLATION_PAIRS` (the re-run's) and :data:`EARLIER_ABLATION_PAIRS` (the earlier
  study's): pairs the paper does not rank, each a switch against the method it changes;
* :func:`with_m1`: a folder's runs beside its ``M = 1`` twin's (methods suffixed ``_m1``);
* :func:`rerun_ablations` and :func:`earlier_ablations`: their paired comparisons;
* :func:`ablation_changes`: the earlier study's ablation verdicts beside the re-run's;
* :func:`plot_context_panels`: the training settings' contexts of one seed, with and without
  the future segment.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.figure import Figure

from ria_core.analysis.contexts import load_contexts
from ria_core.analysis.plots import plot_embedding
from ria_core.experiment.record_earlier import SAME_MEASURE, SHARED_NAMES
from ria_core.experiment.report import Pair, measured_comparisons, paired_comparisons
from ria_core.experiment.results import load_estimates, load_results
from ria_core.experiment.run_folder import CONTEXTS, run_dir_for

ABLATION_PAIRS: tuple[Pair, ...] = (
    Pair("ria_m1", "no_intervention_m1", False),
    Pair("ria", "ria_m1", False),
    Pair("no_intervention", "no_intervention_m1", False),
    Pair("ria_symmetric", "ria", False),
    Pair("no_intervention_symmetric", "no_intervention", False),
    Pair("true_label_symmetric", "true_label", False),
    Pair("ria", "ria_no_dist", False),
    Pair("true_label", "ria", False),
)
"""The re-run's ablations: the future segment (``_m1``: the central pair with ``M = 1``), the
relational head (symmetric against concat), the dist loss and the true-label oracle."""

EARLIER_ABLATION_PAIRS: tuple[Pair, ...] = (
    Pair("ria_symmetric", "ria", False),
    Pair("no_intervention_symmetric", "no_intervention", False),
    Pair("true_label_symmetric", "true_label", False),
    Pair("ria", "ria_no_dist", False),
    Pair("ria", "ria_m1", False),
    Pair("ria_symmetric", "ria_symmetric_m1", False),
    Pair("no_intervention", "no_intervention_m1", False),
    Pair("ria_m1", "no_intervention_m1", False),
)
"""The earlier study's ablations (it also stored ``ria_symmetric`` at ``M = 1``)."""


def with_m1(frame: pd.DataFrame, m1: pd.DataFrame) -> pd.DataFrame:
    """``frame``'s rows and ``m1``'s, the latter's methods suffixed ``_m1``."""
    if m1.empty:
        return frame
    return pd.concat([frame, m1.assign(method=m1["method"] + "_m1")], ignore_index=True)


def rerun_ablations(folder: str | Path, m1_folder: str | Path, env: str = "pendulum"):
    """The re-run's ablation comparisons of ``env``, Holm-corrected over their own family (the
    pairs of :data:`ABLATION_PAIRS` stored, times the five measures); with the runs they read:
    (comparisons, runs, estimates)."""
    runs = load_results(folder).query("env == @env")
    estimates = load_estimates(folder).query("env == @env")
    m1_runs = load_results(m1_folder).query("env == @env")
    m1_estimates = load_estimates(m1_folder).query("env == @env")
    all_runs, all_estimates = with_m1(runs, m1_runs), with_m1(estimates, m1_estimates)
    methods = set(all_estimates["method"])
    pairs = tuple(p for p in ABLATION_PAIRS if {p.method, p.baseline} <= methods)
    table = measured_comparisons(all_estimates, all_runs, env, pairs=pairs)
    return table, all_runs, all_estimates


def earlier_ablations(study: pd.DataFrame, study_m1: pd.DataFrame) -> pd.DataFrame:
    """The earlier study's pendulum ablations, read from raw 95% intervals."""
    return paired_comparisons(
        with_m1(study, study_m1), "pendulum", pairs=EARLIER_ABLATION_PAIRS, correction="none"
    )


def ablation_changes(old: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """For each pair of :data:`ABLATION_PAIRS` that both studies compared, on the measures both
    have: the earlier study's raw verdict (``old``), the re-run's raw and corrected (``new``)."""
    old_verdicts = old.set_index(["method", "baseline", "metric"])["verdict"]
    new_rows = new.set_index(["method", "baseline", "metric"])
    both = set(zip(old["method"], old["baseline"], strict=True))
    return pd.DataFrame(
        [
            {
                "pair": f"{p.method} − {p.baseline}",
                "measure": SHARED_NAMES[m_new],
                "earlier study (raw)": old_verdicts[(p.method, p.baseline, m_old)],
                "re-run (raw)": new_rows.loc[(p.method, p.baseline, m_new), "verdict_raw"],
                "re-run": new_rows.loc[(p.method, p.baseline, m_new), "verdict"],
            }
            for p in ABLATION_PAIRS
            if (p.method, p.baseline) in both
            for m_old, m_new in SAME_MEASURE.items()
        ]
    ).set_index(["pair", "measure"])


CONTEXT_PANELS = (
    ("rerun", "ria", "M = 5"),
    ("rerun", "no_intervention", "M = 5"),
    ("m1", "ria", "M = 1"),
    ("m1", "no_intervention", "M = 1"),
)


def plot_context_panels(
    folder: str | Path, m1_folder: str | Path, seed: int = 0
) -> tuple[Figure, dict[tuple[str, str], float]]:
    """The stored contexts of the nine pendulum training settings of one seed, projected by
    PCA, for ``ria`` and ``no_intervention`` at ``M = 5`` (``folder``) and ``M = 1``
    (``m1_folder``), one colour per setting, each panel titled with its run's stored
    final-step training-settings ARI. Returns the figure and those ARIs by (method, segment)."""
    roots = {"rerun": Path(folder), "m1": Path(m1_folder)}
    runs = {k: load_results(v).query("env == 'pendulum'") for k, v in roots.items()}
    available = [
        p
        for p in CONTEXT_PANELS
        if (run_dir_for(roots[p[0]], "pendulum", p[1], seed) / CONTEXTS).exists()
    ]
    fig, axes = plt.subplots(2, 2, figsize=(10, 8.5), layout="constrained", squeeze=False)
    aris = {}
    for ax, (root, method, segment) in zip(axes.flat, available, strict=False):
        c = load_contexts(run_dir_for(roots[root], "pendulum", method, seed) / CONTEXTS)
        train = ~c.is_test
        frame = runs[root]
        row = frame[(frame["method"] == method) & (frame["seed"] == seed)].iloc[0]
        aris[(method, segment)] = float(row["cluster_train_ari"])
        plot_embedding(
            c.Z[train],
            c.labels[train],
            method="pca",
            label_names=c.names,
            seed=seed,
            ax=ax,
            title=f"{method}, {segment}: ARI {aris[(method, segment)]:.2f}",
        )
    for ax in list(axes.flat)[len(available) :]:
        ax.set_visible(False)
    for ax in list(axes.flat)[1 : len(available)]:
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    return fig, aris
