"""Reading the earlier study (``results/earlier/``) and what changed in the re-run.

The earlier study trained the same methods at the same preset, measured the ``legacy`` way (one
K-means fit of a few settings at each run's final step), from many commits. The research record
keeps it as the record of what that measurement said. This module gives

* :func:`load_earlier`: its two folders (``study`` and ``study_m1``);
* :func:`earlier_answer`: its paired comparisons, raw and Holm-corrected;
* :func:`curve_means`: its mean training-settings ARI per method and step;
* :data:`SAME_MEASURE`, :data:`SHARED_NAMES`, :func:`verdict_changes`: its verdicts beside the
  re-run's on the measures both have;
* :func:`ari_levels` and :func:`levels_text`: how far ``ria``'s ARI levels moved, and why.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ria_core.experiment.report import MEASURED_NAMES, paired_comparisons
from ria_core.experiment.results import load_curves, load_results

METRIC_NAMES: dict[str, str] = {
    "ari_train": "ARI on the training settings",
    "ari_test": "ARI on the test settings",
    "ari_both": "pooled ARI",
    "pred_error_test": "test prediction error",
    "pred_error_train": "train prediction error",
}
"""How the record names the earlier study's five compared metrics."""

SAME_MEASURE: dict[str, str] = {
    "ari_train": "ari_train",
    "ari_test": "ari_test",
    "pred_error_test": "pred_error_norm_test",
}
"""The earlier study's metrics -> the re-run's measure of the same thing."""

SHARED_NAMES: dict[str, str] = {
    "ari_train": MEASURED_NAMES["ari_train"],
    "ari_test": MEASURED_NAMES["ari_test"],
    "pred_error_norm_test": "test prediction error (earlier: raw; re-run: normalised)",
}
"""The names of the shared measures; the error is raw in the earlier study and normalised in the
re-run, so their verdicts compare and their values do not."""


def load_earlier(results: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The earlier study's runs: ``results/earlier/study`` and ``results/earlier/study_m1``
    (empty where not stored)."""
    root = Path(results) / "earlier"
    m1 = root / "study_m1"
    return load_results(root / "study"), (load_results(m1) if m1.exists() else pd.DataFrame())


def earlier_answer(study: pd.DataFrame, env: str = "pendulum"):
    """The earlier study's comparisons of ``env``: (all pairs with raw verdicts, all pairs with
    Holm-corrected verdicts, the pairs the paper ranks with Holm-corrected verdicts)."""
    raw = paired_comparisons(study, env, correction="none")
    corrected = paired_comparisons(study, env)
    return raw, corrected, corrected[corrected["paper_ranks"]]


def curve_means(folder: str | Path, env: str = "pendulum") -> pd.DataFrame:
    """The mean training-settings ARI over seeds, per step (rows) and method (columns)."""
    curves = load_curves(folder)
    return (
        curves[curves["env"] == env]
        .groupby(["method", "steps"])["ari_train"]
        .mean()
        .unstack("method")
    )


def verdict_changes(old_answer: pd.DataFrame, new_answer: pd.DataFrame, baselines) -> pd.DataFrame:
    """The verdicts of ``ria`` against each of ``baselines`` on the measures both studies have:
    the earlier study's (``old_answer``, "—" where it has no such pair) beside the re-run's
    (``new_answer``), indexed by pair and measure."""
    old = old_answer.set_index(["baseline", "metric"])["verdict"]
    new = new_answer.set_index(["baseline", "metric"])["verdict"]
    return pd.DataFrame(
        [
            {
                "pair": f"ria − {b}",
                "measure": SHARED_NAMES[m_new],
                "earlier study": old.get((b, m_old), "—"),
                "re-run": new[(b, m_new)],
            }
            for b in sorted(baselines)
            for m_old, m_new in SAME_MEASURE.items()
        ]
    ).set_index(["pair", "measure"])


def ari_levels(study: pd.DataFrame, estimates: pd.DataFrame) -> dict[str, float]:
    """``ria``'s mean pendulum ARI on the training and the test settings in the earlier study
    (``study``, final step) and in the re-run (``estimates``, the run estimates)."""
    old = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
    new = estimates[(estimates["env"] == "pendulum") & (estimates["method"] == "ria")]
    return {
        "train_old": float(old["cluster_train_ari"].mean()),
        "train_new": float(new["ari_train"].mean()),
        "test_old": float(old["cluster_test_ari"].mean()),
        "test_new": float(new["ari_test"].mean()),
    }


def levels_text(levels: dict[str, float]) -> str:
    """Markdown: how ``ria``'s ARI levels (:func:`ari_levels`) moved, and why."""
    return (
        f"`ria`'s mean training-settings ARI was {levels['train_old']:.2f} in the earlier "
        f"study, on five settings. It is {levels['train_new']:.2f} in the re-run, on nine "
        f"nearer ones. Its test-settings ARI was {levels['test_old']:.2f} on one setting per "
        f"test group (four). It is {levels['test_new']:.2f} on all sixteen, where K-means must "
        "split many more settings, several of them close together. The raw test error was the "
        "mean over the first ten test settings in list order. Those leave out the heaviest "
        "group, whose errors dominate a mean; it is now over all sixteen. The verdicts read "
        "the error in the model's normalised space."
    )
