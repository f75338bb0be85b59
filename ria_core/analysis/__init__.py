"""Array-level analysis of the learned contexts ẑ: clustering scores, ground-truth probes, plots.

Everything here takes plain numpy arrays (``Z`` ``[N, dz]``, ``labels`` / ``env_ids`` /
``traj_ids`` ``[N]``, ``params`` ``[N, p]``), so it works on contexts from any method.
"""

from .clustering import METRICS, cluster_scores, clustering_table, kmeans_labels
from .contexts import Contexts, analysis_settings, collect_contexts, load_contexts, save_contexts
from .plots import (
    embed_2d,
    method_colors,
    plot_embedding,
    plot_pair_scores,
    plot_scores_bar,
    plot_similarity_boxes,
    setting_colors,
    setting_legend_handles,
)
from .probes import distance_rank_correlation, pair_auroc, probe_r2, variance_decomposition

__all__ = [
    "Contexts",
    "analysis_settings",
    "collect_contexts",
    "load_contexts",
    "save_contexts",
    "METRICS",
    "cluster_scores",
    "clustering_table",
    "distance_rank_correlation",
    "embed_2d",
    "kmeans_labels",
    "method_colors",
    "pair_auroc",
    "plot_embedding",
    "plot_pair_scores",
    "plot_scores_bar",
    "plot_similarity_boxes",
    "probe_r2",
    "setting_colors",
    "setting_legend_handles",
    "variance_decomposition",
]
