"""An interactive map of the learned contexts ẑ, for the built book (plotly, works offline).

:func:`context_explorer` draws the 2-D projection of the contexts of one or more methods as a
plotly figure: one colour per setting, dots for training settings and crosses for test settings,
a menu to switch between methods, and a hover label that names the setting, its true parameters
and the episode (trajectory id) each context came from. :func:`figure_html` turns it into an
HTML fragment that carries plotly's JavaScript inline, so the figure works in a built book that
is opened without a network; show it with ``IPython.display.HTML``.

plotly is an optional dependency (the ``book`` extra installs it); importing this module without
it fails with a message that says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np

try:
    import plotly.graph_objects as go
except ImportError as error:  # pragma: no cover - depends on the installation
    raise ImportError(
        "ria_core.analysis.interactive needs plotly: pip install -e '.[book]' (or pip install "
        "plotly)"
    ) from error

from .contexts import Contexts
from .plots import embed_2d, setting_colors, train_frame

TRAIN_SYMBOL, TEST_SYMBOL = "circle", "x"
"""plotly marker symbols of contexts from training and from test settings."""


def _hover_texts(contexts: Contexts, rows: np.ndarray) -> list[str]:
    """One hover label per row: the setting's name, its true parameters, the trajectory id."""
    texts = []
    for i in rows:
        split = "test" if contexts.is_test[i] else "train"
        params = ", ".join(
            f"{name} = {value:g}"
            for name, value in zip(contexts.param_names, contexts.params[i], strict=True)
        )
        texts.append(
            f"<b>{split} setting {int(contexts.labels[i])}</b><br>{params}"
            f"<br>trajectory {int(contexts.traj_ids[i])}"
        )
    return texts


def context_explorer(
    contexts_by_method: Mapping[str, Contexts],
    method: Literal["pca", "tsne"] = "pca",
    fit_on_train: bool = True,
    seed: int = 0,
    title: str | None = None,
) -> go.Figure:
    """An interactive 2-D map of ẑ per method, with a menu to pick the method.

    Each method's contexts are projected on their own (:func:`~ria_core.analysis.plots.embed_2d`);
    with ``fit_on_train`` the PCA is fitted on the training settings' contexts only, so one far
    test setting cannot take over both axes (test contexts are then projected onto the training
    settings' axes) and the view opens on the frame of the static figures (the training
    contexts, padded: :func:`~ria_core.analysis.plots.train_frame`); double-clicking the plot
    zooms out to every context. Every setting is one trace per method, coloured by
    :func:`~ria_core.analysis.plots.setting_colors` (the static figures' colours); the legend
    lists the settings once, and clicking an entry hides that setting for every method.

    Args:
        contexts_by_method: ``{method name: Contexts}``; all must hold the same settings (the
            same ``labels``), e.g. from ``collect_contexts`` with one seed for every method.
        method: ``"pca"`` or ``"tsne"``.
        fit_on_train: PCA only: fit the projection on the training settings' rows.
        seed: ``random_state`` of the projection.
        title: figure title; default names the projection.

    Returns:
        A plotly ``Figure`` with ``len(contexts_by_method) * n_settings`` scatter traces, the
        first method's visible.

    Raises:
        ValueError: no methods, or methods whose contexts come from different settings.
    """
    if not contexts_by_method:
        raise ValueError("contexts_by_method is empty: give at least one method's Contexts")
    methods = list(contexts_by_method)
    first = contexts_by_method[methods[0]]
    uniq = np.unique(first.labels)
    for name, c in contexts_by_method.items():
        if not np.array_equal(np.unique(c.labels), uniq):
            raise ValueError(
                f"the contexts of {name!r} come from settings {np.unique(c.labels).tolist()}, "
                f"those of {methods[0]!r} from {uniq.tolist()}: collect them in the same settings"
            )
    colours = setting_colors(first.labels, first.is_test)
    fig = go.Figure()
    axis_titles: list[tuple[str, str]] = []
    frames: list[tuple[np.ndarray, np.ndarray] | None] = []
    for k, name in enumerate(methods):
        c = contexts_by_method[name]
        fit_rows = ~c.is_test if method == "pca" and fit_on_train and (~c.is_test).any() else None
        Y, labels_2d = embed_2d(c.Z, method=method, seed=seed, fit_rows=fit_rows)
        axis_titles.append(tuple(t.replace("of the fitted rows", "of train") for t in labels_2d))
        frames.append(train_frame(Y, ~c.is_test) if fit_rows is not None else None)
        for label in uniq:
            rows = np.flatnonzero(c.labels == label)
            test = bool(c.is_test[rows[0]])
            fig.add_trace(
                go.Scatter(
                    x=Y[rows, 0],
                    y=Y[rows, 1],
                    mode="markers",
                    name=c.names.get(int(label), str(label)),
                    legendgroup=str(label),
                    showlegend=k == 0,
                    visible=k == 0,
                    marker={
                        "color": colours[label],
                        "symbol": TEST_SYMBOL if test else TRAIN_SYMBOL,
                        "size": 9 if test else 7,
                        "opacity": 0.85,
                        "line": {"width": 0.5, "color": "white"},
                    },
                    text=_hover_texts(c, rows),
                    hovertemplate="%{text}<extra>" + name + "</extra>",
                )
            )
    n = len(uniq)
    buttons = [
        {
            "label": name,
            "method": "update",
            "args": [
                {"visible": [j // n == k for j in range(len(methods) * n)]},
                {
                    "xaxis.title.text": axis_titles[k][0],
                    "yaxis.title.text": axis_titles[k][1],
                    **_ranges(frames[k]),
                },
            ],
        }
        for k, name in enumerate(methods)
    ]
    fit_note = ", fitted on the training settings" if method == "pca" and fit_on_train else ""
    fig.update_layout(
        title={"text": title or f"{method.upper()} of ẑ{fit_note}", "x": 0.98, "xanchor": "right"},
        xaxis_title=axis_titles[0][0],
        yaxis_title=axis_titles[0][1],
        # The method menu sits top left, above the plot; the legend goes below it, so that the
        # figure fits the width of a book page.
        updatemenus=[{"buttons": buttons, "x": 0.0, "xanchor": "left", "y": 1.13}]
        if len(methods) > 1
        else [],
        legend={
            "title": {"text": "dots: train settings, crosses: test (click to hide)", "side": "top"},
            "orientation": "h",
            "y": -0.18,
            "yanchor": "top",
        },
        template="plotly_white",
        height=640,
        margin={"t": 80, "l": 60, "r": 20},
    )
    if frames[0] is not None:
        fig.plotly_relayout(_ranges(frames[0]))  # the first method's view, as its menu entry
        fig.add_annotation(
            text="framed on the training settings: double-click to zoom out to every context",
            xref="paper",
            yref="paper",
            x=0.0,
            y=1.0,
            xanchor="left",
            yanchor="bottom",
            showarrow=False,
            font={"size": 11, "color": "#555"},
        )
    return fig


def _ranges(frame: tuple[np.ndarray, np.ndarray] | None) -> dict:
    """``relayout`` keys of a menu button that open both axes on ``frame`` (``None``: autorange)."""
    if frame is None:
        return {"xaxis.autorange": True, "yaxis.autorange": True}
    lo, hi = frame
    return {
        "xaxis.range": [float(lo[0]), float(hi[0])],
        "yaxis.range": [float(lo[1]), float(hi[1])],
    }


def figure_html(fig: go.Figure, include_plotlyjs: bool = True) -> str:
    """An HTML fragment of ``fig`` that needs no network.

    With ``include_plotlyjs`` the fragment carries plotly.js itself (about 5 MB), so a page
    that shows it loads no script from outside; pass ``False`` for further figures on a page
    that already carries it.

    Args:
        fig: a plotly figure.
        include_plotlyjs: embed plotly.js in the fragment.

    Returns:
        A ``<div>`` and its ``<script>`` elements, no ``<html>`` document around them.
    """
    return fig.to_html(
        full_html=False,
        include_plotlyjs=bool(include_plotlyjs),
        # The mode bar's plotly logo links to plotly's site; the rest of the bar works offline.
        config={"displaylogo": False, "responsive": True},
    )
