"""The introduction's diagram of RIA's pipeline, drawn with matplotlib.

For readers and builders of the book: :func:`draw_pipeline` draws the parts of the method and
how data flows between them; ``python -m ria_core.teaching.pipeline book/_static/pipeline.svg``
(``make figures`` if the Makefile has it) writes the SVG the introduction shows. The SVG holds
its text as paths, so the page needs no font and no network.

The blocks (top row, the forward path): the data, the context encoder ``g``, the context
``z_hat``, the dynamics model ``f`` and the planner (CEM inside MPC), whose actions make new
data. Below: the relational head ``h``, the intervention (ACDE, eq. 5) with its similarity
weights ``w``, and the relation loss (eq. 6) they meet in, whose gradient trains ``g`` and ``h``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

# name: (x, y, text, colour). Forward path in blue, the relational part in orange, the
# planner in green; the coordinates are in a 12 x 5.6 canvas.
BLOCKS: dict[str, tuple[float, float, str, str]] = {
    "data": (1.0, 4.0, "data\ntransitions $(s, a, s')$", "#dbe8f5"),
    "encoder": (3.45, 4.0, "context encoder $g$\nlast $k$ transitions", "#dbe8f5"),
    "context": (5.85, 4.0, r"context $\hat z$", "#dbe8f5"),
    "model": (8.25, 4.0, "dynamics model $f$\n" + r"$(s, a, \hat z) \to s'$", "#dbe8f5"),
    "planner": (10.85, 4.0, "planner\nCEM inside MPC", "#dcefdc"),
    "head": (
        5.85,
        2.45,
        "relational head $h$\n" + r"$\hat z^i, \hat z^j$ same trajectory?",
        "#fbe3cc",
    ),
    "acde": (8.25, 2.45, r"intervention: swap $\hat z$" + "\nACDE (eq. 5)", "#fbe3cc"),
    "weights": (8.25, 0.9, r"weights $w = e^{-d/\beta}$", "#fbe3cc"),
    "loss": (5.85, 0.9, "relation loss (eq. 6)\nsoft target $y + (1-y)w$", "#fbe3cc"),
}
"""The diagram's blocks: centre, label (matplotlib mathtext) and fill colour."""

ARROWS: tuple[tuple[str, str, str], ...] = (
    ("data", "encoder", ""),
    ("encoder", "context", ""),
    ("context", "model", ""),
    ("model", "planner", ""),
    ("context", "head", "pairs"),
    ("model", "acde", ""),
    ("acde", "weights", ""),
    ("head", "loss", ""),
    ("weights", "loss", ""),
)
"""``(from, to, label)`` of every solid arrow between blocks."""

_WIDTH, _HEIGHT = 2.15, 0.95


def draw_pipeline() -> Figure:
    """Draw RIA's pipeline: the blocks of :data:`BLOCKS`, the arrows of :data:`ARROWS`, the
    planner's actions back to the data, and the relation loss's gradient to the encoder."""
    fig, ax = plt.subplots(figsize=(11.5, 5.4))
    ax.set(xlim=(-0.2, 12.1), ylim=(0.2, 5.6))
    ax.set_axis_off()
    for x, y, text, colour in BLOCKS.values():
        ax.add_patch(
            FancyBboxPatch(
                (x - _WIDTH / 2, y - _HEIGHT / 2),
                _WIDTH,
                _HEIGHT,
                boxstyle="round,pad=0.04",
                facecolor=colour,
                edgecolor="0.25",
            )
        )
        ax.text(x, y, text, ha="center", va="center", fontsize=9.5)

    def edge(name: str, towards: str) -> tuple[float, float]:
        """The point of block ``name``'s border that faces block ``towards``."""
        x, y = BLOCKS[name][:2]
        tx, ty = BLOCKS[towards][:2]
        if abs(tx - x) >= abs(ty - y):
            return (x + (_WIDTH / 2 + 0.05) * (1 if tx > x else -1), y)
        return (x, y + (_HEIGHT / 2 + 0.05) * (1 if ty > y else -1))

    for start, end, label in ARROWS:
        a, b = edge(start, end), edge(end, start)
        ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=14, color="0.2"))
        if label:
            ax.text((a[0] + b[0]) / 2 + 0.1, (a[1] + b[1]) / 2 + 0.12, label, fontsize=8)
    # The loop of model-based RL: the planner acts, and its transitions are new data.
    top = BLOCKS["data"][1] + _HEIGHT / 2 + 0.05
    loop_y = top + 0.55
    planner_x, data_x = BLOCKS["planner"][0], BLOCKS["data"][0]
    ax.plot([planner_x, planner_x, data_x], [top, loop_y, loop_y], color="tab:green", lw=1.5)
    ax.add_patch(
        FancyArrowPatch(
            (data_x, loop_y),
            (data_x, top),
            arrowstyle="-|>",
            mutation_scale=14,
            color="tab:green",
            lw=1.5,
        )
    )
    ax.text(
        (planner_x + data_x) / 2,
        loop_y + 0.12,
        "the planner's actions in the environment give new transitions",
        ha="center",
        fontsize=9,
    )
    # The training signal of the relational part: the loss's gradient reaches g (and h).
    loss_x, loss_y = BLOCKS["loss"][:2]
    enc_x, enc_y = BLOCKS["encoder"][:2]
    ax.add_patch(
        FancyArrowPatch(
            (loss_x - _WIDTH / 2 - 0.05, loss_y),
            (enc_x, enc_y - _HEIGHT / 2 - 0.05),
            connectionstyle="angle,angleA=180,angleB=90,rad=0",
            arrowstyle="-|>",
            mutation_scale=14,
            linestyle="--",
            color="tab:orange",
        )
    )
    ax.text(enc_x - 0.1, 1.6, "gradient\ntrains $g$, $h$", ha="right", fontsize=8.5)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> Path:
    """Write the diagram to the path given (``.svg`` or ``.png``) and return it."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path, help="where to write the figure (.svg or .png)")
    args = parser.parse_args(argv)
    fig = draw_pipeline()
    # No date and no random ids in the SVG, so that a rerun of the same code is byte-identical.
    plt.rcParams["svg.hashsalt"] = "ria-pipeline"
    fig.savefig(args.path, metadata={"Date": None} if args.path.suffix == ".svg" else None)
    plt.close(fig)
    return args.path


if __name__ == "__main__":
    main()
