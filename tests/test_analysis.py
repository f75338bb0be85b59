"""Tests of ria_core.analysis on constructed arrays whose answers are known."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from sklearn.datasets import make_blobs

from ria_core.analysis import (
    METRICS,
    cluster_scores,
    clustering_table,
    distance_rank_correlation,
    method_colors,
    pair_auroc,
    plot_embedding,
    plot_pair_scores,
    plot_scores_bar,
    plot_similarity_boxes,
    probe_r2,
    variance_decomposition,
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def _n_points(ax) -> int:
    return sum(len(c.get_offsets()) for c in ax.collections)


# --- clustering -------------------------------------------------------------------------------


def test_cluster_scores_perfect_on_separated_blobs():
    Z, labels = make_blobs(n_samples=300, centers=6, n_features=4, cluster_std=0.05, random_state=1)
    scores = cluster_scores(Z, labels, seed=0)
    assert list(scores) == ["homogeneity", "completeness", "v_measure", "ari", "ami"]
    assert list(scores) == list(METRICS)
    for name, value in scores.items():
        assert isinstance(value, float)
        assert value == pytest.approx(1.0, abs=1e-9), name


def test_cluster_scores_chance_on_random_labels(rng):
    Z, _ = make_blobs(n_samples=600, centers=5, n_features=3, cluster_std=0.1, random_state=2)
    labels = rng.integers(0, 5, size=len(Z))
    scores = cluster_scores(Z, labels, seed=0)
    assert abs(scores["ari"]) < 0.05
    assert abs(scores["ami"]) < 0.05


def test_cluster_scores_deterministic_and_standardize_option(rng):
    Z = rng.normal(size=(200, 3))
    labels = np.repeat(np.arange(4), 50)
    assert cluster_scores(Z, labels, seed=3) == cluster_scores(Z, labels, seed=3)
    # A huge uninformative dimension hides the clusters in raw ẑ; standardising recovers them.
    Z2, lab2 = make_blobs(n_samples=200, centers=4, n_features=6, cluster_std=0.05, random_state=0)
    Z2 = np.hstack([1e-3 * Z2, rng.normal(size=(200, 1))])
    raw = cluster_scores(Z2, lab2, seed=0)["ari"]
    std = cluster_scores(Z2, lab2, seed=0, standardize=True)["ari"]
    assert std > 0.95 > raw
    with pytest.raises(ValueError):
        cluster_scores(Z, np.zeros(200))


def test_clustering_table_layout():
    ours = {
        "RIA": dict.fromkeys(METRICS, 0.9),
        "CaDM": dict.fromkeys(METRICS, 0.5),
    }
    plain = clustering_table(ours, None)
    assert isinstance(plain, pd.DataFrame)
    assert list(plain.index) == ["RIA", "CaDM"]
    assert list(plain.columns) == list(METRICS)

    paper = {
        "_note": "skipped",
        "RIA": [1, 0.932, 0.932, 0.937, 0.931],
        "TMCL": {
            "homogeneity": 0,
            "completeness": 0.298,
            "v_measure": 0.217,
            "ari": 0.088,
            "ami": 0.165,
        },
    }
    both = clustering_table(ours, paper)
    assert list(both.index) == ["RIA", "CaDM", "TMCL"]
    assert both.columns.nlevels == 2
    assert both.loc["RIA", ("ari", "ours")] == 0.9
    assert both.loc["RIA", ("ari", "paper")] == 0.937
    assert np.isnan(both.loc["CaDM", ("ari", "paper")])
    assert np.isnan(both.loc["TMCL", ("ami", "ours")])
    assert both.loc["TMCL", ("ami", "paper")] == 0.165


# --- probes -----------------------------------------------------------------------------------


def _settings(rng, n_env=12, per_env=40):
    """Two log-uniform parameters per environment, ``per_env`` rows each."""
    env_params = np.exp(rng.uniform(np.log(0.2), np.log(1.8), size=(n_env, 2)))
    env_ids = np.repeat(np.arange(n_env), per_env)
    return env_params[env_ids], env_ids


def test_probe_recovers_linear_map(rng):
    params, env_ids = _settings(rng)
    A = rng.normal(size=(2, 5))
    Z = np.log(params) @ A + 1e-3 * rng.normal(size=(len(params), 5))
    r2 = probe_r2(Z, params, ["mass", "length"], groups=env_ids, seed=0)
    assert set(r2) == {"mass", "length"}
    assert min(r2.values()) > 0.95


def test_probe_noise_gives_no_r2(rng):
    params, env_ids = _settings(rng)
    Z = rng.normal(size=(len(params), 8))
    r2 = probe_r2(Z, params, ["mass", "length"], groups=env_ids, seed=0)
    assert max(r2.values()) < 0.1


def test_probe_groups_prevent_trajectory_leak(rng):
    n_traj, per_traj = 30, 10
    traj_ids = np.repeat(np.arange(n_traj), per_traj)
    params = np.exp(rng.normal(size=n_traj))[traj_ids]
    # ẑ identifies the trajectory but carries nothing about the parameter beyond memorisation.
    Z = np.eye(n_traj)[traj_ids] + 1e-3 * rng.normal(size=(len(traj_ids), n_traj))
    leaky = probe_r2(Z, params, ["mass"], groups=None, seed=0)["mass"]
    grouped = probe_r2(Z, params, ["mass"], groups=traj_ids, seed=0)["mass"]
    assert leaky > 0.8
    assert grouped < 0.2


def test_probe_constant_parameter_is_nan(rng):
    params, env_ids = _settings(rng)
    params[:, 1] = 1.0
    r2 = probe_r2(np.log(params[:, :1]), params, ["mass", "length"], groups=env_ids)
    assert r2["mass"] > 0.95
    assert np.isnan(r2["length"])


def test_distance_rank_correlation(rng):
    params, _ = _settings(rng, n_env=8, per_env=5)
    logp = np.log(params)
    dp = np.linalg.norm(logp[:, None] - logp[None], axis=-1)
    assert distance_rank_correlation(np.sqrt(dp) + 3 * dp**2, params) == pytest.approx(1.0)
    d_rand = rng.uniform(size=dp.shape)
    assert abs(distance_rank_correlation(d_rand, params)) < 0.1
    # The lower triangle is ignored.
    d_upper = np.triu(dp, 1) + np.tril(d_rand, -1)
    assert distance_rank_correlation(d_upper, params) == pytest.approx(1.0)


def test_variance_decomposition(rng):
    n_env, n_traj, per_traj = 5, 4, 6
    env_ids = np.repeat(np.arange(n_env), n_traj * per_traj)
    # Trajectory ids restart in every environment: the pair (env, traj) is the trajectory.
    traj_ids = np.tile(np.repeat(np.arange(n_traj), per_traj), n_env)
    n = len(env_ids)

    Z = rng.normal(size=(n, 3))
    shares = variance_decomposition(Z, env_ids, traj_ids)
    assert set(shares) == {"env", "traj", "residual"}
    assert sum(shares.values()) == pytest.approx(1.0)

    Z_env = rng.normal(size=(n_env, 3))[env_ids]
    assert variance_decomposition(Z_env, env_ids, traj_ids)["env"] == pytest.approx(1.0)

    traj_key = env_ids * n_traj + traj_ids
    Z_traj = rng.normal(size=(n_env * n_traj, 3))[traj_key]
    Z_traj -= np.stack([Z_traj[env_ids == e].mean(0) for e in range(n_env)])[env_ids]
    assert variance_decomposition(Z_traj, env_ids, traj_ids)["traj"] == pytest.approx(1.0)

    Z_res = rng.normal(size=(n, 3))
    for t in np.unique(traj_key):
        Z_res[traj_key == t] -= Z_res[traj_key == t].mean(0)
    assert variance_decomposition(Z_res, env_ids, traj_ids)["residual"] == pytest.approx(1.0)


def test_pair_auroc():
    labels = np.repeat(np.arange(3), 4)
    same = labels[:, None] == labels[None]
    assert pair_auroc(same.astype(float), same) == pytest.approx(1.0)
    assert pair_auroc(np.ones_like(same, float), same) == pytest.approx(0.5)


# --- plots ------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["pca", "tsne"])
def test_plot_embedding_counts_points(rng, method):
    Z, labels = make_blobs(n_samples=60, centers=4, n_features=5, random_state=0)
    is_test = labels == 3
    fig = plot_embedding(Z, labels, method=method, is_test=is_test, label_names={0: "m=0.5"})
    try:
        ax = fig.axes[0]
        assert _n_points(ax) == 60
        assert len(ax.collections) == 2  # train dots, test crosses
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "m=0.5" in texts and "test setting" in texts
    finally:
        plt.close(fig)


def test_plot_embedding_many_labels_uses_colorbar(rng):
    labels = np.repeat(np.arange(20), 5)
    Z = rng.normal(size=(100, 3)) + labels[:, None]
    fig, ax = plt.subplots()
    try:
        out = plot_embedding(Z, labels, ax=ax, title="x")
        assert out is fig
        assert _n_points(ax) == 100
        assert len(fig.axes) == 2  # the axes and its colorbar
    finally:
        plt.close(fig)


def test_plot_similarity_boxes(rng):
    labels = np.repeat([0.5, 0.75, 1.0, 1.25], 50)
    w = np.clip(rng.normal(0.3 + 0.5 * (labels == 1.0), 0.1), 0, 1)
    fig = plot_similarity_boxes(w, labels, anchor_label=1.0, title="pendulum")
    try:
        ax = fig.axes[0]
        assert len(ax.patches) == 4
        anchor_face = ax.patches[2].get_facecolor()
        assert anchor_face != ax.patches[0].get_facecolor()
        with pytest.raises(ValueError):
            plot_similarity_boxes(w, labels, anchor_label=9.0)
    finally:
        plt.close("all")


@pytest.mark.parametrize("kind", ["hist", "violin"])
def test_plot_pair_scores(rng, kind):
    labels = np.repeat(np.arange(4), 10)
    same = labels[:, None] == labels[None]
    scores = np.clip(0.2 + 0.6 * same + 0.1 * rng.normal(size=same.shape), 0, 1)
    fig = plot_pair_scores(scores, same, kind=kind, bins=20)
    try:
        ax = fig.axes[0]
        if kind == "hist":
            assert len(ax.patches) == 2 * 20
        else:
            assert len(ax.get_xticks()) == 2
        assert "AUROC" in ax.get_title()
    finally:
        plt.close(fig)


def test_plot_scores_bar():
    fig = plot_scores_bar({"RIA": dict.fromkeys(METRICS, 0.9), "CaDM": dict.fromkeys(METRICS, 0.4)})
    try:
        assert len(fig.axes[0].patches) == 2 * len(METRICS)
    finally:
        plt.close(fig)


def test_contexts_round_trip_through_npz_without_pickles(tmp_path):
    from ria_core.analysis import Contexts, load_contexts, save_contexts

    c = Contexts(
        Z=np.arange(12, dtype=np.float32).reshape(4, 3),
        labels=np.array([0, 0, 5, 5]),
        params=np.array([[1.0, 2.0]] * 4),
        traj_ids=np.array([0, 0, 1, 1]),
        is_test=np.array([False, False, True, True]),
        param_names=("mass", "length"),
        names={0: "train mass=1 length=2", 5: "test mass=1 length=2"},
    )
    save_contexts(c, tmp_path / "contexts.npz")
    back = load_contexts(tmp_path / "contexts.npz")
    for field in ("Z", "labels", "params", "traj_ids", "is_test"):
        assert np.array_equal(getattr(back, field), getattr(c, field)), field
    assert back.param_names == c.param_names and back.names == c.names


def test_contexts_subset_keeps_the_chosen_rows_and_only_their_setting_names(rng):
    c = _far_setting_contexts(rng)
    mass = c.setting_values("mass")
    sub = c.subset(mass == 1.0)  # settings 0 and 3 have mass 1.0
    assert len(sub) == 20 and set(sub.labels) == {0, 3}
    assert sub.names == {0: "train a", 3: "train d"}
    assert np.array_equal(sub.Z, c.Z[mass == 1.0])
    assert np.array_equal(sub.traj_ids, c.traj_ids[mass == 1.0])
    assert not sub.is_test.any() and sub.param_names == c.param_names
    with pytest.raises(ValueError, match="bool mask of shape \\(50,\\)"):
        c.subset(np.arange(50))
    with pytest.raises(ValueError, match="unknown parameter 'damping'; allowed: mass, length"):
        c.setting_values("damping")


def test_analysis_of_a_family_with_a_zero_parameter(tmp_path):
    # cripple_halfcheetah's parameter is a joint index, 0 included: `ria analyse` (run by every
    # sweep) crashed on it once, in the ACDE-vs-parameter rank correlation's log distances.
    from ria_core import Config, train
    from ria_core.experiment.runs import analyse_run

    cfg = Config.for_scale(
        "smoke", env="cripple_halfcheetah", iterations=1, episodes_per_iteration=2
    )
    result = train(cfg, run_dir=tmp_path / "run", progress=False)
    report = analyse_run(result, episodes_per_setting=1)
    assert np.isfinite(report["acde_param_spearman"])
    assert (tmp_path / "run" / "analysis.json").exists()


# --- method colours ---------------------------------------------------------------------------


def test_method_colors_one_distinct_colour_per_method():
    from ria_core.method.methods import METHODS

    colours = method_colors(METHODS)
    assert set(colours) == set(METHODS)
    assert len(set(colours.values())) == len(METHODS)


def test_method_colors_same_in_every_call_and_case_insensitive():
    a = method_colors(["ria", "no_intervention", "true_label"])
    b = method_colors(["true_label", "RIA"])
    assert b["RIA"] == a["ria"]
    assert b["true_label"] == a["true_label"]
    # The colour of a method does not depend on which others share the figure.
    assert method_colors(["no_intervention"])["no_intervention"] == a["no_intervention"]


def test_method_colors_non_methods_get_colours_no_method_has():
    from ria_core.method.methods import METHODS

    colours = method_colors(["paper", "ria", "ours"])
    method_palette = set(method_colors(METHODS).values())
    assert colours["paper"] != colours["ours"]
    assert not {colours["paper"], colours["ours"]} & method_palette


def test_method_colors_too_many_other_names_is_an_error():
    with pytest.raises(ValueError, match="not methods"):
        method_colors([f"x{i}" for i in range(20)])


# --- readable embeddings: train-fitted PCA, a frame on the training settings, setting colours --


def _far_setting_contexts(rng):
    """Four tight training settings near the origin and one test setting 1000x farther away."""
    from ria_core.analysis import Contexts

    centres = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1000, 1000, 0]], float)
    labels = np.repeat([0, 1, 2, 3, 7], 10)
    Z = centres[np.repeat(np.arange(5), 10)] + 0.01 * rng.normal(size=(50, 3))
    params = np.repeat([[1.0, 1.0], [0.8, 1.2], [1.2, 0.8], [1.0, 1.2], [1.6, 0.2]], 10, axis=0)
    return Contexts(
        Z=Z,
        labels=labels,
        params=params,
        traj_ids=np.repeat(np.arange(10), 5),
        is_test=labels == 7,
        param_names=("mass", "length"),
        names={0: "train a", 1: "train b", 2: "train c", 3: "train d", 7: "test far"},
    )


def test_embed_2d_fitted_on_train_rows_keeps_their_axes(rng):
    from ria_core.analysis import embed_2d

    c = _far_setting_contexts(rng)
    pooled, _ = embed_2d(c.Z, "pca")
    fitted, labels = embed_2d(c.Z, "pca", fit_rows=~c.is_test)
    train = ~c.is_test
    # Pooled, the far setting takes PC 1 and the four training settings share one point of it.
    assert np.ptp(pooled[train, 0]) < 0.01 * np.ptp(pooled[:, 0])
    # Fitted on the training rows, their three directions span both axes at unit scale.
    assert np.ptp(fitted[train, 0]) > 0.9 and np.ptp(fitted[train, 1]) > 0.9
    assert "of the fitted rows" in labels[0]
    with pytest.raises(ValueError, match="fit_rows"):
        embed_2d(c.Z, "pca", fit_rows=np.ones(3, bool))
    with pytest.raises(ValueError, match="PCA only"):
        embed_2d(c.Z, "tsne", fit_rows=train)


def test_plot_embedding_train_view_frames_the_training_settings(rng):
    c = _far_setting_contexts(rng)
    fig = plot_embedding(
        c.Z, c.labels, "pca", is_test=c.is_test, label_names=c.names, train_view=True
    )
    try:
        ax = fig.axes[0]
        assert _n_points(ax) == 50  # nothing is dropped: the far rows sit on the frame's edge
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert x1 - x0 < 10 and y1 - y0 < 10  # the frame is the training settings' (unit) scale
        for coll in ax.collections:
            xy = coll.get_offsets()
            assert (xy[:, 0] >= x0 - 1e-9).all() and (xy[:, 0] <= x1 + 1e-9).all()
        notes = [t.get_text() for t in ax.texts]
        assert any("10 contexts beyond the frame" in t and "test far" in t for t in notes)
    finally:
        plt.close(fig)


def test_setting_colors_keep_train_and_test_hues_apart():
    from ria_core.analysis import setting_colors, setting_legend_handles

    labels = np.array([0, 30, 60, 90, 120, 121, 125, 129, 133])
    is_test = labels > 120
    colours = setting_colors(labels, is_test)
    assert list(colours) == labels.tolist()
    assert len(set(colours.values())) == 9
    train_hues = {colours[u] for u in labels[~is_test]}
    assert not train_hues & {colours[u] for u in labels[is_test]}
    handles = setting_legend_handles(labels, is_test, {0: "nominal"})
    assert [h.get_label() for h in handles][:2] == ["nominal", "30"]
    assert [h.get_label() for h in handles][-2:] == ["train setting", "test setting"]
    assert handles[5].get_marker() == "X" and handles[0].get_marker() == "o"
    many = setting_colors(np.arange(20))
    assert len(set(many.values())) == 20


def test_context_explorer_hover_names_setting_parameters_and_trajectory(rng):
    from ria_core.analysis import setting_colors
    from ria_core.analysis.interactive import context_explorer, figure_html

    c = _far_setting_contexts(rng)
    other = _far_setting_contexts(np.random.default_rng(1))
    fig = context_explorer({"ria": c, "cadm": other})
    assert len(fig.data) == 2 * 5  # one trace per setting and method
    assert [t.visible for t in fig.data] == [True] * 5 + [False] * 5
    assert sum(len(t.x) for t in fig.data[:5]) == 50
    far = fig.data[4]
    assert far.marker.symbol == "x" and fig.data[0].marker.symbol == "circle"
    # The colours of the static figures: train and test settings never share a hue.
    assert far.marker.color == setting_colors(c.labels, c.is_test)[7]
    assert "of train" in fig.layout.xaxis.title.text
    assert far.text[0] == "<b>test setting 7</b><br>mass = 1.6, length = 0.2<br>trajectory 8"
    buttons = fig.layout.updatemenus[0].buttons
    assert [b.label for b in buttons] == ["ria", "cadm"]
    # The view opens on the static figures' frame: every training context inside, the far
    # test setting (its 10 contexts) beyond it; each menu entry frames its own method.
    (x_lo, x_hi), (y_lo, y_hi) = fig.layout.xaxis.range, fig.layout.yaxis.range
    inside = [
        (x_lo <= x <= x_hi) and (y_lo <= y <= y_hi) for x, y in zip(far.x, far.y, strict=True)
    ]
    assert not any(inside)
    for t in fig.data[:4]:
        assert all(x_lo <= x <= x_hi for x in t.x) and all(y_lo <= y <= y_hi for y in t.y)
    assert buttons[0].args[1]["xaxis.range"] == [x_lo, x_hi]
    assert buttons[1].args[1]["xaxis.range"] != [x_lo, x_hi]
    assert "double-click" in fig.layout.annotations[0].text
    tsne = context_explorer({"ria": c}, "tsne")
    assert tsne.layout.xaxis.range is None and not tsne.layout.annotations
    assert buttons[1].args[0]["visible"] == [False] * 5 + [True] * 5
    html = figure_html(fig)
    assert "<html" not in html and "Plotly.newPlot" in html
    assert 'src="http' not in html and "cdn.plot.ly/plotly" not in html
    assert len(html) > 1_000_000  # plotly.js itself is in the fragment
    assert len(figure_html(fig, include_plotlyjs=False)) < 200_000
    with pytest.raises(ValueError, match="same settings"):
        context_explorer({"ria": c, "few": _subset(c, c.labels != 7)})
    with pytest.raises(ValueError, match="empty"):
        context_explorer({})


def _subset(c, rows):
    from dataclasses import replace

    return replace(
        c,
        Z=c.Z[rows],
        labels=c.labels[rows],
        params=c.params[rows],
        traj_ids=c.traj_ids[rows],
        is_test=c.is_test[rows],
    )


def test_plot_embedding_grid_one_panel_per_method_one_legend(rng):
    from ria_core.analysis import plot_embedding_grid

    c = _far_setting_contexts(rng)
    fig = plot_embedding_grid({"a": c, "b": c, "c": c, "d": c}, "pca", ncols=3)
    try:
        visible = [ax for ax in fig.axes if ax.get_visible()]
        assert [ax.get_title() for ax in visible] == ["a", "b", "c", "d"]
        assert len(fig.axes) == 6  # a 2 x 3 grid, the last two hidden
        assert all(ax.get_legend() is None for ax in fig.axes)
        texts = [t.get_text() for t in fig.legends[0].get_texts()]
        assert texts == ["train a", "train b", "train c", "train d", "test far"] + [
            "train setting",
            "test setting",
        ]
        assert all(_n_points(ax) == 50 for ax in visible)
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="empty"):
        plot_embedding_grid({})


# --- chapter 3: pair kinds, block means and the ACDE figures ------------------------------------


def test_pair_masks_split_the_off_diagonal_pairs_by_kind():
    from ria_core.analysis import PAIR_KINDS, pair_masks

    # Trajectories 0 and 1 share setting 7; trajectory 2 has setting 8.
    traj = np.array([0, 0, 1, 2])
    env = np.array([7, 7, 7, 8])
    masks = pair_masks(traj, env)
    assert list(masks) == list(PAIR_KINDS)
    pairs = {kind: {tuple(p) for p in np.argwhere(m)} for kind, m in masks.items()}
    assert pairs["same trajectory"] == {(0, 1), (1, 0)}
    assert pairs["same setting, other trajectory"] == {(0, 2), (2, 0), (1, 2), (2, 1)}
    assert pairs["different settings"] == {(i, 3) for i in range(3)} | {(3, i) for i in range(3)}
    # Every off-diagonal pair is of exactly one kind.
    total = sum(m.astype(int) for m in masks.values())
    np.testing.assert_array_equal(total, 1 - np.eye(4, dtype=int))
    with pytest.raises(ValueError, match="two different env_ids"):
        pair_masks(np.array([0, 0]), np.array([1, 2]))
    with pytest.raises(ValueError, match=r"\[N\]"):
        pair_masks(np.array([0, 1]), np.array([1]))


def test_block_means_by_hand():
    from ria_core.analysis import block_means

    d = np.array(
        [
            [0.0, 1.0, 4.0],
            [1.0, 0.0, 6.0],
            [4.0, 6.0, 0.0],
        ]
    )
    means, labels = block_means(d, np.array(["b", "b", "a"]))
    np.testing.assert_array_equal(labels, ["a", "b"])
    # "a" has one row: no pair of two different rows inside it.
    assert np.isnan(means[0, 0])
    assert means[1, 1] == pytest.approx(1.0)  # d[0, 1] and d[1, 0]; the zero diagonal left out
    assert means[0, 1] == pytest.approx(5.0) == means[1, 0]  # (4 + 6) / 2
    with pytest.raises(ValueError, match=r"\[N, N\]"):
        block_means(d[:2], np.array([0, 0, 1]))


def test_plot_acde_blocks_draws_the_matrix_and_the_block_means():
    from ria_core.analysis import plot_acde_blocks

    # Two trajectories of two rows each; settings (1, 1) and (e, 1): log distance 1.
    d = np.array(
        [
            [0.0, 0.1, 2.0, 2.0],
            [0.1, 0.0, 2.0, 2.0],
            [2.0, 2.0, 0.0, 0.3],
            [2.0, 2.0, 0.3, 0.0],
        ]
    )
    params = np.array([[1.0, 1.0], [1.0, 1.0], [np.e, 1.0], [np.e, 1.0]])
    fig = plot_acde_blocks(d, np.array([5, 5, 9, 9]), params)
    try:
        heat, scatter = fig.axes[0], fig.axes[1]
        np.testing.assert_array_equal(heat.images[0].get_array(), d)
        between, within = (c.get_offsets() for c in scatter.collections)
        np.testing.assert_allclose(between, [[1.0, 2.0]])
        np.testing.assert_allclose(within, [[0.0, 0.1], [0.0, 0.3]])
        assert [t.get_text() for t in scatter.get_legend().get_texts()] == [
            "two trajectories",
            "within one trajectory",
        ]
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="positive params"):
        plot_acde_blocks(d, np.array([5, 5, 9, 9]), -params)


def test_plot_cost_curves_guide_grows_as_b_squared_through_the_last_point():
    from ria_core.analysis import plot_cost_curves

    timings = {"slow": {4: 0.004, 8: 0.010}, "fast": {4: 0.001, 8: 0.002, 16: 0.005}}
    fig = plot_cost_curves(timings, labels={"slow": "the loop"}, guide="fast")
    try:
        ax = fig.axes[0]
        slow, fast, guide = ax.lines
        np.testing.assert_allclose(slow.get_ydata(), [4.0, 10.0])  # milliseconds
        np.testing.assert_allclose(guide.get_xdata(), [4, 8, 16])
        np.testing.assert_allclose(guide.get_ydata(), [5.0 / 16, 5.0 / 4, 5.0])
        assert [t.get_text() for t in ax.get_legend().get_texts()][:2] == ["the loop", "fast"]
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="guide must be one of"):
        plot_cost_curves(timings, guide="acde")


def test_plot_subsample_errors_anchors_the_finite_population_curve():
    from ria_core.analysis import plot_subsample_errors

    errors = {2: np.array([0.3, 0.5]), 8: np.array([0.1, 0.1])}
    fig = plot_subsample_errors(errors, {2: 0.2, 8: 0.05}, n_total=16)
    try:
        ax = fig.axes[0]
        curve = ax.lines[-1]
        fpc = np.sqrt((16 - np.array([2, 8])) / (np.array([2, 8]) * 15))
        np.testing.assert_allclose(curve.get_ydata(), 0.4 * fpc / fpc[0])
        np.testing.assert_allclose(ax.lines[-2].get_ydata(), [0.2, 0.05])
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="n_total - 1"):
        plot_subsample_errors(errors, {2: 0.2, 8: 0.05}, n_total=8)


def test_plot_distance_to_similarity_one_histogram_per_kind_present():
    from ria_core.analysis import pair_masks, plot_distance_to_similarity

    traj = np.array([0, 0, 1, 1])
    env = np.array([0, 0, 1, 1])  # no two trajectories share a setting
    d = np.abs(np.arange(4)[:, None] - np.arange(4)[None, :]).astype(float)
    w = np.exp(-d / (0.6 * d.std()))
    fig = plot_distance_to_similarity(d, w, 0.6, pair_masks(traj, env), betas=(0.6, 2.0))
    try:
        curves, hists = fig.axes
        assert len(curves.lines) == 3  # two beta curves and the batch's points
        np.testing.assert_allclose(curves.lines[-1].get_ydata(), w[~np.eye(4, dtype=bool)])
        labels = [t.get_text() for t in hists.get_legend().get_texts()]
        assert labels == ["same trajectory", "different settings"]
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="constant"):
        plot_distance_to_similarity(np.zeros((2, 2)), np.ones((2, 2)), 0.6, {})


def test_plot_state_effect_shares_the_bins_of_all_groups(rng):
    from ria_core.analysis import plot_state_effect

    grid = np.linspace(-1, 1, 5)
    groups = {"z = -1": rng.normal(-1, 0.1, 100), "z = +1": rng.normal(1, 0.1, 100)}
    fig = plot_state_effect(grid, 2 * grid, groups, s_star=0.0)
    try:
        left, right = fig.axes
        np.testing.assert_allclose(left.lines[0].get_ydata(), 2 * grid)
        assert [t.get_text() for t in right.get_legend().get_texts()] == list(groups)
        edges = [p.get_path().vertices[:, 0] for p in right.patches]
        assert edges[0].min() == pytest.approx(edges[1].min())  # one set of bins for both
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="empty"):
        plot_state_effect(grid, grid, {})


def test_train_frame_pads_the_training_rows_box_by_half_its_span():
    from ria_core.analysis import train_frame

    Y = np.array([[0.0, 0.0], [2.0, 1.0], [100.0, -50.0]])
    lo, hi = train_frame(Y, np.array([True, True, False]))
    np.testing.assert_allclose(lo, [-1.0, -0.5])  # FRAME_PAD = 0.5 of the span (2, 1)
    np.testing.assert_allclose(hi, [3.0, 1.5])
    with pytest.raises(ValueError, match="at least one training row"):
        train_frame(Y, np.zeros(3, bool))
