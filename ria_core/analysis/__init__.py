"""Array-level analysis of the learned contexts ẑ: clustering scores, ground-truth probes, plots.

Everything here takes plain numpy arrays (``Z`` ``[N, dz]``, ``labels`` / ``env_ids`` /
``traj_ids`` ``[N]``, ``params`` ``[N, p]``), so it works on contexts from any method.
"""

from .clustering import (
    METRICS,
    cluster_scores,
    clustering_table,
    context_measures,
    kmeans_labels,
    kmeans_solutions,
    knn_accuracy,
    silhouette,
)
from .contexts import Contexts, analysis_settings, collect_contexts, load_contexts, save_contexts
from .plots import (
    PAIR_KIND_COLOURS,
    embed_2d,
    method_colors,
    plot_acde_blocks,
    plot_cost_curves,
    plot_distance_to_similarity,
    plot_embedding,
    plot_embedding_grid,
    plot_pair_scores,
    plot_planner_budget,
    plot_scores_bar,
    plot_similarity_boxes,
    plot_state_effect,
    plot_subsample_errors,
    setting_colors,
    setting_legend_handles,
    train_frame,
)
from .probes import (
    PAIR_KINDS,
    block_means,
    distance_rank_correlation,
    pair_auroc,
    pair_masks,
    probe_r2,
    variance_decomposition,
)
from .run_scores import anchor_label, context_distances, head_scores

__all__ = [
    "Contexts",
    "anchor_label",
    "context_distances",
    "head_scores",
    "analysis_settings",
    "collect_contexts",
    "load_contexts",
    "save_contexts",
    "METRICS",
    "cluster_scores",
    "context_measures",
    "kmeans_solutions",
    "knn_accuracy",
    "silhouette",
    "clustering_table",
    "distance_rank_correlation",
    "embed_2d",
    "kmeans_labels",
    "method_colors",
    "pair_auroc",
    "plot_embedding",
    "plot_embedding_grid",
    "plot_pair_scores",
    "plot_scores_bar",
    "plot_similarity_boxes",
    "probe_r2",
    "setting_colors",
    "setting_legend_handles",
    "train_frame",
    "variance_decomposition",
    "PAIR_KINDS",
    "block_means",
    "pair_masks",
    "PAIR_KIND_COLOURS",
    "plot_acde_blocks",
    "plot_cost_curves",
    "plot_distance_to_similarity",
    "plot_state_effect",
    "plot_subsample_errors",
    "plot_planner_budget",
]
