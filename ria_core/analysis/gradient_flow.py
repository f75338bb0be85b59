"""Which loss term sends gradient to which network, for each method, measured with autograd.

A method (:class:`ria_core.method.methods.MethodSpec`) switches loss terms on and off, and the model
built for it has some of four networks: the context encoder g, the dynamics model f, the
relational head h and CaDM's backward model b. Which term trains which network follows from
the code (what is detached, what sits under ``torch.no_grad``, where z enters), and
:func:`gradient_flow` measures it rather than stating it: for each method it builds a small
untrained model with the library's factory (:func:`ria_core.method.factory.build_model`), draws one
batch of random-action data the way the trainer does (:class:`ria_core.method.data.SegmentSampler`),
computes every term of :func:`ria_core.method.objective.compute_losses`, back-propagates each term
*alone* (unweighted) and records, for every network, the norm of the gradient it receives.

A network counts as reached when that norm is above zero. At a random initialisation and on a
random batch, a term whose graph reaches a network's parameters gives them a nonzero gradient
(exact zeros would need a coincidence of measure zero); a term whose graph does not reach them
gives exactly zero (autograd returns no gradient at all). :func:`plot_gradient_flow` draws the
result as one grid: methods down, (loss term, network) across.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ria_core.envs import get_family
from ria_core.method.config import Config
from ria_core.method.data import SegmentSampler, TransitionDataset
from ria_core.method.factory import build_model
from ria_core.method.methods import METHODS, get_method
from ria_core.method.objective import compute_losses
from ria_core.method.rollout import RandomPolicy, collect

NETWORKS: dict[str, str] = {
    "encoder": "encoder g",
    "dynamics": "dynamics model f",
    "head": "relational head h",
    "backward_model": "backward model b",
}
"""Attribute of the model wrapper -> its name in the book, for the four networks a method may
have (:class:`ria_core.method.dynamics.ContextualDynamics`)."""

TERMS: dict[str, str] = {
    "nll": "prediction (eq. 1)",
    "reg": "PETS regulariser",
    "relation": "relation (eq. 2 / 6)",
    "dist": "dist",
    "backward": "backward (CaDM)",
}
"""Loss terms of :func:`ria_core.method.objective.compute_losses` (the columns of ``losses.csv``
that are losses) -> their name in the book."""

BASE_METHODS: tuple[str, ...] = tuple(m for m in METHODS if not m.endswith("_symmetric"))
"""The methods without the ``_symmetric`` twins (a twin differs from its base method only in
the head's form, not in where gradients go)."""


def network_parameters(model: torch.nn.Module) -> dict[str, list[torch.nn.Parameter]]:
    """The parameters of each of the model's networks (:data:`NETWORKS`; a network the method
    does not have is left out).

    Raises:
        ValueError: the model has trainable parameters outside the four networks (a new
            network would otherwise be left out of the measurement unnoticed).
    """
    groups = {
        name: list(getattr(model, name).parameters())
        for name in NETWORKS
        if getattr(model, name, None) is not None
    }
    grouped = {id(p) for params in groups.values() for p in params}
    stray = [n for n, p in model.named_parameters() if p.requires_grad and id(p) not in grouped]
    if stray:
        raise ValueError(f"parameters outside the networks {list(NETWORKS)}: {stray}")
    return groups


def gradient_flow(
    methods: Iterable[str] = BASE_METHODS,
    config: Config | None = None,
    seed: int = 0,
) -> pd.DataFrame:
    """Which loss term sends gradient to which network, for each of ``methods``.

    Args:
        methods: method names (default: every method but the ``_symmetric`` twins).
        config: the sizes and batch to measure with (default: the ``smoke`` preset on the
            pendulum, which has every part of the model at a fraction of the cost; where
            gradients go does not depend on the sizes). Its ``method`` is replaced by each of
            ``methods`` in turn.
        seed: seed of the model's initialisation, the data and the batch.

    Returns:
        One row per (method, term, network), with columns ``method``, ``term``, ``network``,
        ``used`` (the method computes this term), ``exists`` (the method's model has this
        network), ``grad_norm`` (the norm of the term's gradient over the network's parameters;
        NaN where the term is not used or the network does not exist) and ``reaches``
        (``grad_norm > 0``; False where not applicable).
    """
    base = Config.for_scale("smoke", env="pendulum", seed=seed) if config is None else config
    spec = get_family(base.env)
    low, high = spec.action_bounds()
    # Enough trajectories that a batch draws distinct ones, as the trainer's batches do.
    n_traj = base.batch_size // base.segments_per_trajectory
    trajs = collect(
        base.env,
        "train",
        n_traj,
        RandomPolicy(low, high, seed=seed),
        seed=seed,
        history_len=base.model.history_len,
    )
    dataset = TransitionDataset(history_len=base.model.history_len)
    dataset.add(trajs)
    sampler = SegmentSampler(
        dataset,
        base.batch_size,
        base.segments_per_trajectory,
        np.random.default_rng(seed),
        base.future_length,
    )
    batch = dataset.batch(sampler.sample_index(), future_length=base.future_length)

    rows = []
    for name in methods:
        method = get_method(name)
        config = base.replace(method=name)
        torch.manual_seed(seed)
        model = build_model(config)
        model.fit_normalizers(dataset)
        model.train()
        groups = network_parameters(model)
        terms = compute_losses(model, batch, method, config, torch.Generator().manual_seed(seed))
        for term in TERMS:
            grads = {}
            if term in terms:
                params = [p for ps in groups.values() for p in ps]
                flat = torch.autograd.grad(
                    terms[term], params, retain_graph=True, allow_unused=True
                )
                at = 0
                for network, ps in groups.items():
                    sq = sum(
                        float(g.detach().square().sum())
                        for g in flat[at : at + len(ps)]
                        if g is not None
                    )
                    grads[network] = math.sqrt(sq)
                    at += len(ps)
            for network in NETWORKS:
                norm = grads.get(network, math.nan)
                rows.append(
                    {
                        "method": name,
                        "term": term,
                        "network": network,
                        "used": term in terms,
                        "exists": network in groups,
                        "grad_norm": norm,
                        "reaches": bool(norm > 0),
                    }
                )
    return pd.DataFrame(rows)


def reach_table(flow: pd.DataFrame) -> pd.DataFrame:
    """:func:`gradient_flow`'s rows as a table: methods down, (term, network) across, each
    cell ``"yes"`` (gradient), ``"no"`` (the term is used and the network exists, but no
    gradient reaches it) or ``""`` (not applicable)."""
    cell = np.where(flow["reaches"], "yes", np.where(flow["used"] & flow["exists"], "no", ""))
    table = flow.assign(cell=cell).pivot(index="method", columns=["term", "network"], values="cell")
    methods = list(dict.fromkeys(flow["method"]))
    columns = [(t, n) for t in TERMS for n in NETWORKS if (t, n) in table.columns]
    return table.loc[methods, columns]


def plot_gradient_flow(flow: pd.DataFrame, title: str | None = None) -> Figure:
    """The grid of :func:`gradient_flow`: one row per method, one block of columns per loss
    term, one column per network in each block. Dark: the term sends gradient to the network;
    light grey with a 0: the term is computed and the network exists, but no gradient reaches it;
    white: the method has no such term or no such network."""
    methods = list(dict.fromkeys(flow["method"]))
    terms = [t for t in TERMS if flow.loc[flow["term"] == t, "used"].any()]
    n_net = len(NETWORKS)
    state = np.zeros((len(methods), len(terms) * n_net))
    indexed = flow.set_index(["method", "term", "network"])
    for r, method in enumerate(methods):
        for b, term in enumerate(terms):
            for c, network in enumerate(NETWORKS):
                row = indexed.loc[(method, term, network)]
                state[r, b * n_net + c] = (
                    2 if row["reaches"] else 1 if (row["used"] and row["exists"]) else 0
                )
    fig, ax = plt.subplots(
        figsize=(1.0 + 0.42 * state.shape[1], 1.4 + 0.36 * len(methods)), layout="constrained"
    )
    cmap = ListedColormap(["white", "#e6e6e6", "#2c5f8a"])
    ax.imshow(state, cmap=cmap, vmin=0, vmax=2, aspect="auto")
    for r in range(state.shape[0]):
        for c in range(state.shape[1]):
            if state[r, c] == 1:
                ax.text(c, r, "0", ha="center", va="center", color="0.45", fontsize=7)
    # Grid lines between cells, heavier between the terms' blocks.
    ax.set_xticks(np.arange(-0.5, state.shape[1]), minor=True)
    ax.set_yticks(np.arange(-0.5, state.shape[0]), minor=True)
    ax.grid(which="minor", color="0.75", lw=0.5)
    ax.tick_params(which="minor", length=0)
    for b in range(1, len(terms)):
        ax.axvline(b * n_net - 0.5, color="k", lw=1.2)
    short = {"encoder": "g", "dynamics": "f", "head": "h", "backward_model": "b"}
    ax.set_xticks(range(state.shape[1]), [short[n] for _ in terms for n in NETWORKS])
    ax.set_yticks(range(len(methods)), methods)
    top = ax.secondary_xaxis("top")
    top.set_xticks(
        [b * n_net + (n_net - 1) / 2 for b in range(len(terms))], [TERMS[t] for t in terms]
    )
    top.tick_params(length=0)
    ax.set_xlabel(
        "network reached: g encoder, f dynamics model, h relational head, b backward model"
    )
    keys = [
        Patch(facecolor=cmap(2), label="the term sends gradient to the network"),
        Patch(facecolor=cmap(1), edgecolor="0.75", label="0: computed, no gradient reaches it"),
        Patch(facecolor="white", edgecolor="0.75", label="no such term or network"),
    ]
    fig.legend(handles=keys, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
