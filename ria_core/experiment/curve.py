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

from ria_core.analysis.clustering import cluster_scores, kmeans_solutions, knn_accuracy
from ria_core.analysis.contexts import encode_contexts, measurement_episodes
from ria_core.experiment.evaluation import measurement_data, prediction_error, transition_errors
from ria_core.method.config import Config

CURVE_COLUMNS = (
    "steps",
    "ari_train",
    "ari_test",
    "ari_both",
    "pred_error_train",
    "pred_error_test",
    "knn_train",
    "knn_test",
    "knn_both",
    "pred_error_norm_train",
    "pred_error_norm_test",
)
"""Columns of ``curve.csv`` (clustering columns are NaN for methods without a context; the
``knn_*`` and ``pred_error_norm_*`` columns are NaN under the ``legacy`` measurement)."""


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
        # The seeds of ria_core.experiment.runs.evaluate_run and
        # ria_core.experiment.runs.analyse_run.
        self.test_data = measurement_data(config, "test", seed=config.seed + 20_000)
        self.train_data = measurement_data(config, "train", seed=config.seed + 30_000)
        self.episodes = measurement_episodes(config) if uses_context else None
        self.balanced = config.measurement == "balanced"
        self.rows: list[dict[str, float]] = []

    @torch.no_grad()
    def __call__(self, model, steps: int) -> dict[str, float]:
        """Score ``model`` after ``steps`` gradient steps; the row is also kept in ``rows``."""
        was_training = model.training
        model.eval()
        row = dict.fromkeys(CURVE_COLUMNS, float("nan"))
        row["steps"] = float(steps)
        for split, data in (("train", self.train_data), ("test", self.test_data)):
            if self.balanced:
                errors = transition_errors(model, data)
                row[f"pred_error_{split}"] = float(errors["raw"].mean())
                row[f"pred_error_norm_{split}"] = float(errors["normalised"].mean())
            else:
                row[f"pred_error_{split}"] = prediction_error(model, data)
        if self.episodes is not None:
            per_episode = self.config.analysis_contexts if self.balanced else 20
            contexts = encode_contexts(model, self.config.env, self.episodes, per_episode)
            Z, labels, groups = contexts.Z, contexts.labels, contexts.traj_ids
            masks = {"train": ~contexts.is_test, "test": contexts.is_test, "both": None}
            for split, mask in masks.items():
                z, y, g = (
                    (Z, labels, groups) if mask is None else (Z[mask], labels[mask], groups[mask])
                )
                if len(np.unique(y)) < 2:
                    continue
                if self.balanced:
                    row[f"ari_{split}"] = kmeans_solutions(z, y, self.config.kmeans_restarts)["ari"]
                    row[f"knn_{split}"] = knn_accuracy(z, y, g)
                else:
                    row[f"ari_{split}"] = cluster_scores(z, y, seed=0)["ari"]
        model.train(was_training)
        self.rows.append(row)
        return row
