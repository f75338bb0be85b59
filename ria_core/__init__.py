"""ria_core: the Relational Intervention Approach (Guo, Gong, Tao, ICLR 2022) in PyTorch.

Entry points: :func:`train` (Algorithm 1) with a :class:`Config` from ``Config.for_scale()``;
the dynamics families in :mod:`ria_core.envs`; the intervention in
:mod:`ria_core.method.intervention`; the losses in :mod:`ria_core.method.losses`; planning in
:mod:`ria_core.planning`.

The package is also the notebooks' one public face: ``from ria_core import cached_run,
collect_contexts, ...`` gives every name the chapters use (``ria_core.PUBLIC`` says which module
each comes from). Those names are imported on first use, so ``import ria_core`` stays as
light as its configuration and training code.
"""

from __future__ import annotations

import importlib
from typing import Any

from ria_core.experiment.run_folder import TrainResult as TrainResult
from ria_core.experiment.run_folder import load_run as load_run
from ria_core.experiment.training import train as train

# Re-exported eagerly ('X as X'): these are what ``import ria_core`` loads anyway.
from ria_core.method.config import Config as Config
from ria_core.method.config import ModelConfig as ModelConfig
from ria_core.method.config import current_scale as current_scale

PUBLIC: dict[str, tuple[str, str]] = {
    "analysis_settings": ("ria_core.analysis", "analysis_settings"),
    "anchor_label": ("ria_core.analysis", "anchor_label"),
    "block_means": ("ria_core.analysis", "block_means"),
    "cluster_scores": ("ria_core.analysis", "cluster_scores"),
    "kmeans_solutions": ("ria_core.analysis", "kmeans_solutions"),
    "knn_accuracy": ("ria_core.analysis", "knn_accuracy"),
    "context_measures": ("ria_core.analysis", "context_measures"),
    "clustering_table": ("ria_core.analysis", "clustering_table"),
    "collect_contexts": ("ria_core.analysis", "collect_contexts"),
    "context_distances": ("ria_core.analysis", "context_distances"),
    "distance_rank_correlation": ("ria_core.analysis", "distance_rank_correlation"),
    "head_scores": ("ria_core.analysis", "head_scores"),
    "load_contexts": ("ria_core.analysis", "load_contexts"),
    "method_colors": ("ria_core.analysis", "method_colors"),
    "pair_auroc": ("ria_core.analysis", "pair_auroc"),
    "pair_masks": ("ria_core.analysis", "pair_masks"),
    "plot_acde_blocks": ("ria_core.analysis", "plot_acde_blocks"),
    "plot_cost_curves": ("ria_core.analysis", "plot_cost_curves"),
    "plot_planner_budget": ("ria_core.analysis", "plot_planner_budget"),
    "plot_distance_to_similarity": ("ria_core.analysis", "plot_distance_to_similarity"),
    "plot_embedding": ("ria_core.analysis", "plot_embedding"),
    "plot_embedding_grid": ("ria_core.analysis", "plot_embedding_grid"),
    "plot_pair_scores": ("ria_core.analysis", "plot_pair_scores"),
    "plot_scores_bar": ("ria_core.analysis", "plot_scores_bar"),
    "plot_similarity_boxes": ("ria_core.analysis", "plot_similarity_boxes"),
    "plot_state_effect": ("ria_core.analysis", "plot_state_effect"),
    "plot_subsample_errors": ("ria_core.analysis", "plot_subsample_errors"),
    "probe_r2": ("ria_core.analysis", "probe_r2"),
    "variance_decomposition": ("ria_core.analysis", "variance_decomposition"),
    "gradient_flow": ("ria_core.analysis.gradient_flow", "gradient_flow"),
    "plot_gradient_flow": ("ria_core.analysis.gradient_flow", "plot_gradient_flow"),
    "relation_base_rates": ("ria_core.analysis.relation_base_rate", "relation_base_rates"),
    "plot_forest": ("ria_core.analysis.forest", "plot_forest"),
    "context_explorer": ("ria_core.analysis.interactive", "context_explorer"),
    "figure_html": ("ria_core.analysis.interactive", "figure_html"),
    "cde_by_conditioning": ("ria_core.teaching.causal", "cde_by_conditioning"),
    "cde_by_intervention": ("ria_core.teaching.causal", "cde_by_intervention"),
    "cde_closed_form": ("ria_core.teaching.causal", "cde_closed_form"),
    "draw_causal_graph": ("ria_core.teaching.causal", "draw_causal_graph"),
    "total_effect_closed_form": ("ria_core.teaching.causal", "total_effect_closed_form"),
    "TransitionSCM": ("ria_core.teaching.causal", "TransitionSCM"),
    "STUDY_EPOCHS": ("ria_core.method.config", "STUDY_EPOCHS"),
    "SegmentSampler": ("ria_core.method.data", "SegmentSampler"),
    "families": ("ria_core.envs", "families"),
    "FamilySpec": ("ria_core.envs", "FamilySpec"),
    "get_family": ("ria_core.envs", "get_family"),
    "make": ("ria_core.envs", "make"),
    "register_family": ("ria_core.envs", "register_family"),
    "grid": ("ria_core.envs.settings", "grid"),
    "positive": ("ria_core.envs.spec", "positive"),
    "evaluate_returns": ("ria_core.experiment.evaluation", "evaluate_returns"),
    "planned_curve_points": ("ria_core.experiment.evaluation", "planned_curve_points"),
    "projected_run_seconds": ("ria_core.experiment.evaluation", "projected_run_seconds"),
    "heldout_data": ("ria_core.experiment.evaluation", "heldout_data"),
    "open_loop_errors": ("ria_core.experiment.evaluation", "open_loop_errors"),
    "prediction_error": ("ria_core.experiment.evaluation", "prediction_error"),
    "pick_settings": ("ria_core.experiment.evaluation", "pick_settings"),
    "summarise_returns": ("ria_core.experiment.evaluation", "summarise_returns"),
    "replay_actions": ("ria_core.teaching.lessons", "replay_actions"),
    "angle_from_bottom": ("ria_core.teaching.lessons", "angle_from_bottom"),
    "sign_changes": ("ria_core.teaching.lessons", "sign_changes"),
    "torque_gain": ("ria_core.teaching.lessons", "torque_gain"),
    "free_swing_frequency": ("ria_core.teaching.lessons", "free_swing_frequency"),
    "observe_after": ("ria_core.teaching.lessons", "observe_after"),
    "PENDULUM_DT": ("ria_core.teaching.lessons", "PENDULUM_DT"),
    "cde_estimates": ("ria_core.teaching.lessons", "cde_estimates"),
    "format_cde_estimates": ("ria_core.teaching.lessons", "format_cde_estimates"),
    "clustered_contexts": ("ria_core.teaching.lessons", "clustered_contexts"),
    "base_rate_loss": ("ria_core.teaching.lessons", "base_rate_loss"),
    "fit_head_and_measure": ("ria_core.teaching.lessons", "fit_head_and_measure"),
    "live_head_summary": ("ria_core.teaching.lessons", "live_head_summary"),
    "head_notes": ("ria_core.teaching.lessons", "head_notes"),
    "LOGIT_COLUMNS": ("ria_core.teaching.lessons", "LOGIT_COLUMNS"),
    "check": ("ria_core.teaching.exercises", "check"),
    "check_form": ("ria_core.teaching.exercises", "check_form"),
    "chapter_card": ("ria_core.teaching.chapter_times", "chapter_card"),
    "solutions_enabled": ("ria_core.teaching.exercises", "solutions_enabled"),
    "LinearToy": ("ria_core.teaching.demos", "LinearToy"),
    "acde_per_pair_loop": ("ria_core.teaching.demos", "acde_per_pair_loop"),
    "best_time": ("ria_core.teaching.demos", "best_time"),
    "config_field": ("ria_core.teaching.demos", "config_field"),
    "collected_transitions": ("ria_core.teaching.demos", "collected_transitions"),
    "networks_reached": ("ria_core.teaching.demos", "networks_reached"),
    "TwoBumps": ("ria_core.teaching.demos", "TwoBumps"),
    "RecordingObjective": ("ria_core.teaching.demos", "RecordingObjective"),
    "CountingModel": ("ria_core.teaching.demos", "CountingModel"),
    "acde": ("ria_core.method.intervention", "acde"),
    "pairwise_l1": ("ria_core.method.intervention", "pairwise_l1"),
    "similarity_weights": ("ria_core.method.intervention", "similarity_weights"),
    "relation_loss": ("ria_core.method.losses", "relation_loss"),
    "get_method": ("ria_core.method.methods", "get_method"),
    "METHODS": ("ria_core.method.methods", "METHODS"),
    "classifier_mi_details": ("ria_core.teaching.mi", "classifier_mi_details"),
    "gaussian_mi": ("ria_core.teaching.mi", "gaussian_mi"),
    "mi_from_logits": ("ria_core.teaching.mi", "mi_from_logits"),
    "sample_correlated_gaussians": ("ria_core.teaching.mi", "sample_correlated_gaussians"),
    "make_relational_head": ("ria_core.method.networks.heads", "make_relational_head"),
    "PREDICTION_ERROR": ("ria_core.paper", "PREDICTION_ERROR"),
    "TEST_RETURNS": ("ria_core.paper", "TEST_RETURNS"),
    "CEMConfig": ("ria_core.planning", "CEMConfig"),
    "CEMOptimizer": ("ria_core.planning", "CEMOptimizer"),
    "MPCAgent": ("ria_core.planning", "MPCAgent"),
    "ModelScorer": ("ria_core.planning", "ModelScorer"),
    "model_agent": ("ria_core.planning", "model_agent"),
    "TruePendulumModel": ("ria_core.planning", "TruePendulumModel"),
    "as_text": ("ria_core.experiment.report", "as_text"),
    "Pair": ("ria_core.experiment.report", "Pair"),
    "PAIRS": ("ria_core.experiment.report", "PAIRS"),
    "MEASURED": ("ria_core.experiment.report", "MEASURED"),
    "MEASURED_NAMES": ("ria_core.experiment.report", "MEASURED_NAMES"),
    "measured_table": ("ria_core.experiment.report", "measured_table"),
    "ESTIMATE_POINTS": ("ria_core.experiment.results", "ESTIMATE_POINTS"),
    "CONVERGED_CHANGE": ("ria_core.experiment.results", "CONVERGED_CHANGE"),
    "SPREAD_INERTIA": ("ria_core.analysis.clustering", "SPREAD_INERTIA"),
    "paired_comparisons": ("ria_core.experiment.report", "paired_comparisons"),
    "measured_comparisons": ("ria_core.experiment.report", "measured_comparisons"),
    "plot_curves": ("ria_core.experiment.report", "plot_curves"),
    "plot_return_curves": ("ria_core.experiment.report", "plot_return_curves"),
    "returns_table": ("ria_core.experiment.report", "returns_table"),
    "setting_returns_table": ("ria_core.experiment.report", "setting_returns_table"),
    "return_comparisons": ("ria_core.experiment.report", "return_comparisons"),
    "group_returns": ("ria_core.experiment.report", "group_returns"),
    "group_errors": ("ria_core.experiment.report", "group_errors"),
    "group_return_comparisons": ("ria_core.experiment.report", "group_return_comparisons"),
    "return_group_names": ("ria_core.experiment.report", "return_group_names"),
    "RETURN_PAIRS": ("ria_core.experiment.report", "RETURN_PAIRS"),
    "iterations_to_plateau": ("ria_core.experiment.report", "iterations_to_plateau"),
    "PLATEAU_TOLERANCE": ("ria_core.experiment.report", "PLATEAU_TOLERANCE"),
    "load_return_curves": ("ria_core.experiment.results", "load_return_curves"),
    "load_setting_returns": ("ria_core.experiment.results", "load_setting_returns"),
    "prediction_table": ("ria_core.experiment.report", "prediction_table"),
    "study_clustering_table": ("ria_core.experiment.report", "study_clustering_table"),
    "bootstrap_ci": ("ria_core.experiment.results", "bootstrap_ci"),
    "load_losses": ("ria_core.experiment.results", "load_losses"),
    "load_curves": ("ria_core.experiment.results", "load_curves"),
    "load_estimates": ("ria_core.experiment.results", "load_estimates"),
    "load_results": ("ria_core.experiment.results", "load_results"),
    "load_setting_errors": ("ria_core.experiment.results", "load_setting_errors"),
    "mean_std_table": ("ria_core.experiment.results", "mean_std_table"),
    "null_exclusion_rate": ("ria_core.experiment.results", "null_exclusion_rate"),
    "paired_difference": ("ria_core.experiment.results", "paired_difference"),
    "holm_levels": ("ria_core.experiment.results", "holm_levels"),
    "t_interval": ("ria_core.experiment.results", "t_interval"),
    "with_paper": ("ria_core.experiment.results", "with_paper"),
    "verdict_robustness": ("ria_core.experiment.robustness", "verdict_robustness"),
    "load_robustness": ("ria_core.experiment.robustness", "load_robustness"),
    "rerun_drift": ("ria_core.experiment.robustness", "rerun_drift"),
    "write_robustness": ("ria_core.experiment.robustness", "write_robustness"),
    "FindingsEvidence": ("ria_core.experiment.findings", "FindingsEvidence"),
    "findings_table": ("ria_core.experiment.findings", "findings_table"),
    "findings_markdown": ("ria_core.experiment.findings", "findings_markdown"),
    "findings_html": ("ria_core.experiment.findings", "findings_html"),
    "control_sentences": ("ria_core.experiment.findings", "control_sentences"),
    "gap_shares": ("ria_core.experiment.control", "gap_shares"),
    "findings_verdict_counts": ("ria_core.experiment.findings", "findings_verdict_counts"),
    "sweep_minutes": ("ria_core.experiment.findings", "sweep_minutes"),
    "collect": ("ria_core.method.rollout", "collect"),
    "RandomPolicy": ("ria_core.method.rollout", "RandomPolicy"),
    "cached_run": ("ria_core.experiment.runs", "cached_run"),
    "action_bounds": ("ria_core.method.factory", "action_bounds"),
    "compute_losses": ("ria_core.method.objective", "compute_losses"),
    "make_agent": ("ria_core.method.factory", "make_agent"),
    "read_config": ("ria_core.experiment.run_folder", "read_config"),
    "read_iterations": ("ria_core.experiment.run_folder", "read_iterations"),
    "read_metrics": ("ria_core.experiment.run_folder", "read_metrics"),
    "run_dir_for": ("ria_core.experiment.run_folder", "run_dir_for"),
    "CONTEXTS": ("ria_core.experiment.run_folder", "CONTEXTS"),
}
"""Name -> (module, attribute) of every lazily exported name."""

__all__ = sorted(
    ["Config", "ModelConfig", "TrainResult", "current_scale", "load_run", "train", *PUBLIC]
)
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    try:
        module, attribute = PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'ria_core' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value  # the next lookup is a plain one
    return value


def __dir__() -> list[str]:
    return __all__
