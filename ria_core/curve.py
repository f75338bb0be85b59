"""Learning curves: what the model and its contexts have learned after a given number of steps.

A :class:`LearningCurve` probes a model during training (``Config.curve_points`` times, at
epoch ends evenly spaced over the run, plus once before the first step) and records, per
point: the gradient steps so far, the K-means clustering scores of the contexts (training
settings only, test settings only, pooled) and the one-step prediction errors on held-out
training and test settings.

The probe data are fixed when the curve is built and are the same ones the final evaluation and
``ria analyse`` use (same seeds), so the last point of the curve equals the run's reported
figures. The probe draws no random numbers from the trainer's generators: recording a curve
does not change the run.
"""

from __future__ import annotations

import numpy as np
import torch

from ria_core.analysis.clustering import cluster_scores
from ria_core.analysis.contexts import analysis_episodes, encode_contexts
from ria_core.config import Config
from ria_core.evaluation import heldout_data, prediction_error

CURVE_COLUMNS = (
    "steps",
    "ari_train",
    "ari_test",
    "ari_both",
    "pred_error_train",
    "pred_error_test",
)
"""Columns of ``curve.csv`` (clustering columns are NaN for methods without a context)."""


def curve_epochs(total_epochs: int, points: int) -> list[int]:
    """Indices (0-based) of the epochs after which a curve point is taken: ``points`` of them,
    evenly spaced, the last epoch always included."""
    if points <= 0 or total_epochs <= 0:
        return []
    return sorted({int(round(x)) for x in np.linspace(0, total_epochs - 1, points + 1)[1:]})


class LearningCurve:
    """Probe a model on fixed held-out data; one call -> one row of the curve.

    Args:
        config: the run's configuration (family, method, seed, evaluation sizes).
        uses_context: whether the method learns a context (else no clustering columns).
    """

    def __init__(self, config: Config, uses_context: bool) -> None:
        self.config = config
        # The seeds of ria_core.runs.evaluate_run and ria_core.analysis.report.analyse_run.
        self.test_data = heldout_data(config, "test", seed=config.seed + 20_000)
        self.train_data = heldout_data(config, "train", seed=config.seed + 30_000)
        self.episodes = analysis_episodes(config, "both", 2, seed=0) if uses_context else None
        self.rows: list[dict[str, float]] = []

    @torch.no_grad()
    def __call__(self, model, steps: int) -> dict[str, float]:
        """Score ``model`` after ``steps`` gradient steps; the row is also kept in ``rows``."""
        was_training = model.training
        model.eval()
        row = {
            "steps": float(steps),
            "pred_error_train": prediction_error(model, self.train_data),
            "pred_error_test": prediction_error(model, self.test_data),
        }
        for split in ("train", "test", "both"):
            row[f"ari_{split}"] = float("nan")
        if self.episodes is not None:
            contexts = encode_contexts(model, self.config.env, self.episodes)
            Z, labels = contexts.Z, contexts.labels
            masks = {"train": ~contexts.is_test, "test": contexts.is_test, "both": None}
            for split, mask in masks.items():
                z, y = (Z, labels) if mask is None else (Z[mask], labels[mask])
                if len(np.unique(y)) > 1:
                    row[f"ari_{split}"] = cluster_scores(z, y, seed=0)["ari"]
        model.train(was_training)
        self.rows.append(row)
        return row
