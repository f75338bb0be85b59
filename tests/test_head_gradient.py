"""Why the paper's concat head cannot cluster contexts: at its optimum z gets no gradient.

On fixed clustered contexts (balanced clusters that overlap a little, labels = cluster ids),
each head's own parameters are trained to the optimum of the relation loss (eq. 2 with
environment labels). The concat head's logit is additive, u(z_i) + v(z_j) + c; with every row
of the label matrix holding the same number of positives, its optimum is u = v = 0 and c = the
base rate, where the loss's gradient to z vanishes: the encoder learns nothing from the
relation term. The symmetric head separates the pairs, and its gradient keeps pulling each
cluster together (a step along it makes the clusters tighter relative to their spacing).
"""

import pytest
import torch

from ria_core.analysis.probes import pair_auroc
from ria_core.method.losses import relation_loss
from ria_core.method.networks.heads import make_relational_head


def _clustered(n_clusters=4, per_cluster=8, z_dim=10, spread=1.0, seed=0):
    g = torch.Generator().manual_seed(seed)
    centres = torch.randn(n_clusters, z_dim, generator=g)
    labels = torch.arange(n_clusters).repeat_interleave(per_cluster)
    z = centres[labels] + spread * torch.randn(len(labels), z_dim, generator=g)
    return z, labels[:, None] == labels[None, :]


def _spread_ratio(z, same):
    """Mean within-cluster over mean between-cluster squared distance (smaller: tighter)."""
    d = torch.cdist(z, z).square()
    off = ~torch.eye(len(z), dtype=torch.bool)
    return float(d[same & off].mean() / d[~same].mean())


def _fit_head(kind, z, same, steps=1500):
    torch.manual_seed(0)
    head = make_relational_head(kind, z.shape[1])
    opt = torch.optim.Adam(head.parameters(), lr=0.02)
    for _ in range(steps):
        opt.zero_grad()
        relation_loss(head(z), same).backward()
        opt.step()
    return head


@pytest.mark.parametrize("kind", ["concat", "symmetric"])
def test_head_optimum_and_the_gradient_it_leaves_for_z(kind):
    z, same = _clustered()
    head = _fit_head(kind, z, same)
    z = z.clone().requires_grad_(True)
    loss = relation_loss(head(z), same)
    (grad,) = torch.autograd.grad(loss, z)
    auroc = pair_auroc(torch.sigmoid(head(z)).detach().numpy(), same.numpy())
    # The base-rate loss: the BCE of a constant prediction p = 7/31 (positives per row, i != j).
    p = 7 / 31
    base = -(p * torch.log(torch.tensor(p)) + (1 - p) * torch.log(torch.tensor(1 - p)))
    if kind == "concat":
        assert float(loss.detach()) == pytest.approx(float(base), abs=1e-4)
        assert 0.4 < auroc < 0.6  # no better than chance
        assert grad.norm() < 1e-4, float(grad.norm())
    else:
        assert float(loss.detach()) < 0.5 * float(base)
        assert auroc > 0.95
        assert grad.norm() > 1e-2, float(grad.norm())
        stepped = z.detach() - 0.5 * grad / grad.norm()
        assert _spread_ratio(stepped, same) < _spread_ratio(z.detach(), same)
