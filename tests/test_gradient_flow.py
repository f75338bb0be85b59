"""ria_core.analysis.gradient_flow measures, with autograd, what the objective's code says.

Each fact below is read off ria_core.method.objective and ria_core.method.dynamics, and the
measurement must find it:

* the relation loss is the head's BCE on ``head.pairwise_logits(z)``: it reaches g and h, and
  never f, since eq. 6's weights w are computed under ``torch.no_grad`` and detached;
* the dist loss is an ACDE, a difference of f's predictions under two contexts: g and f, not h;
* the prediction loss is f's NLL on (s, a, z): g and f, never h or b;
* PETS' regulariser is ``model.dynamics.regularization()``: f only, for every method;
* CaDM's backward loss is b's NLL on (s', a, z): b and g, not f.
"""

from __future__ import annotations

import pandas as pd
import pytest
import torch

from ria_core.analysis.gradient_flow import (
    BASE_METHODS,
    NETWORKS,
    TERMS,
    gradient_flow,
    network_parameters,
    plot_gradient_flow,
    reach_table,
)
from ria_core.method.config import Config
from ria_core.method.factory import build_model


@pytest.fixture(scope="module")
def flow() -> pd.DataFrame:
    return gradient_flow()


def reached(flow: pd.DataFrame, method: str, term: str) -> set[str]:
    rows = flow[(flow["method"] == method) & (flow["term"] == term)]
    return set(rows.loc[rows["reaches"], "network"])


def test_one_row_per_method_term_and_network(flow):
    assert len(flow) == len(BASE_METHODS) * len(TERMS) * len(NETWORKS)
    assert not flow.duplicated(["method", "term", "network"]).any()
    # Nothing is reached that does not exist or is not computed.
    assert not (flow["reaches"] & ~(flow["used"] & flow["exists"])).any()


@pytest.mark.parametrize("method", ["no_intervention", "ria", "true_label", "ria_no_dist"])
def test_the_relation_loss_reaches_the_encoder_and_the_head_not_the_dynamics(flow, method):
    assert reached(flow, method, "relation") == {"encoder", "head"}


@pytest.mark.parametrize("method", ["ria", "true_label", "ria_backward"])
def test_the_dist_loss_reaches_the_encoder_and_the_dynamics_not_the_head(flow, method):
    assert reached(flow, method, "dist") == {"encoder", "dynamics"}


@pytest.mark.parametrize("method", BASE_METHODS)
def test_the_prediction_loss_and_the_regulariser(flow, method):
    # PETS has no context; the known-parameters control's context is given, not encoded.
    encoded = method not in ("pets", "known_params")
    assert reached(flow, method, "nll") == ({"encoder", "dynamics"} if encoded else {"dynamics"})
    assert reached(flow, method, "reg") == {"dynamics"}


@pytest.mark.parametrize("method", ["cadm", "ria_backward"])
def test_the_backward_loss_reaches_the_backward_model_and_the_encoder(flow, method):
    assert reached(flow, method, "backward") == {"backward_model", "encoder"}


def test_which_terms_and_networks_each_method_has(flow):
    used = flow[flow["used"]].groupby("method")["term"].agg(set)
    assert used["pets"] == used["tmcl"] == {"nll", "reg"}
    assert used["no_intervention"] == {"nll", "reg", "relation"}
    assert used["ria"] == {"nll", "reg", "relation", "dist"}
    assert used["cadm"] == {"nll", "reg", "backward"}
    exists = flow[flow["exists"]].groupby("method")["network"].agg(set)
    assert exists["pets"] == {"dynamics"}
    assert exists["tmcl"] == {"encoder", "dynamics"}
    assert exists["ria_backward"] == set(NETWORKS)


def test_every_parameter_belongs_to_one_network():
    model = build_model(Config.for_scale("smoke", method="ria_backward"))
    groups = network_parameters(model)
    assert sum(len(ps) for ps in groups.values()) == len(list(model.parameters()))
    model.extra = torch.nn.Linear(2, 2)  # a network the measurement does not know
    with pytest.raises(ValueError, match="extra"):
        network_parameters(model)


def test_the_table_and_the_figure(flow):
    table = reach_table(flow)
    assert list(table.index) == list(BASE_METHODS)
    assert table.loc["no_intervention", ("relation", "dynamics")] == "no"
    assert table.loc["no_intervention", ("relation", "head")] == "yes"
    assert table.loc["pets", ("relation", "head")] == ""
    fig = plot_gradient_flow(flow)
    assert len(fig.axes[0].get_yticklabels()) == len(BASE_METHODS)
