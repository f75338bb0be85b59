"""Mutual information and the relation loss: the probabilistic-classifier estimator.

The paper's appendix ("Connection between Relation Loss and Mutual Information") follows
Tsai et al. (2020): a classifier ``h`` that tells pairs drawn from the joint ``P_XY`` (``C = 1``)
from pairs drawn from the product of marginals ``P_X P_Y`` (``C = 0``) is trained with exactly the
binary cross-entropy of the relation loss (eq. 2). Bayes' rule turns the optimal classifier into
the density ratio,

    log p(x, y) / (p(x) p(y)) = log p(C=0) / p(C=1) + logit h(x, y),

so averaging the right-hand side over joint pairs estimates ``I(X; Y)``. This module provides
the estimator (:func:`classifier_mi`), the ground truth it is checked against (:func:`gaussian_mi`
for correlated Gaussians) and the sampler for that test case.

Notation: ``n`` samples, ``dx`` / ``dy`` feature sizes; ``x`` is ``[n, dx]``, ``y`` is ``[n, dy]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ria_core.method.networks.heads import make_relational_head

__all__ = [
    "DEFAULT_LR",
    "HEADS",
    "ClassifierMIResult",
    "classifier_mi",
    "classifier_mi_details",
    "gaussian_mi",
    "mi_from_logits",
    "sample_correlated_gaussians",
]

HEADS: tuple[str, ...] = ("mlp", "quadratic", "concat", "symmetric")
"""Classifier heads for :func:`classifier_mi`:

* ``"mlp"`` -- an MLP on the concatenation ``[x; y]`` (the flexible default);
* ``"quadratic"`` -- ``logit = q([x; y])`` for a full quadratic form ``q``: for Gaussians the true
  log density ratio is quadratic, so this head is well specified (useful as a reference);
* ``"concat"`` -- the paper's relational head, one linear layer on ``[x; y]``
  (:class:`ria_core.method.networks.heads.ConcatRelationalHead`). Its logit is ``u(x) + v(y)``,
  which cannot express dependence, so its MI estimate stays near 0 whatever the truth;
* ``"symmetric"`` -- :class:`ria_core.method.networks.heads.SymmetricRelationalHead`,
  ``b - s ||P x - P y||^2``; needs ``dx == dy``.
"""

DEFAULT_LR: dict[str, float] = {"mlp": 5e-3, "quadratic": 0.1, "concat": 3e-2, "symmetric": 0.1}
"""Adam learning rate per head when ``lr`` is ``None`` (tuned on correlated Gaussians)."""


def gaussian_mi(rho: float, dim: int = 1) -> float:
    """Closed-form MI (nats) of ``dim`` independent pairs of standard Gaussians with correlation
    ``rho``: ``I = -(dim / 2) log(1 - rho^2)``.

    Raises:
        ValueError: unless ``-1 < rho < 1`` and ``dim >= 1``.
    """
    if not -1.0 < rho < 1.0:
        raise ValueError(f"rho must lie in (-1, 1), got {rho}")
    if dim < 1:
        raise ValueError(f"dim must be >= 1, got {dim}")
    return -0.5 * dim * math.log1p(-rho * rho)


def sample_correlated_gaussians(
    n: int, rho: float, dim: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` draws of ``(x, y)``, each ``[n, dim]``: standard normal coordinates with
    ``corr(x_d, y_d) = rho`` and independence across coordinates, so the MI is
    :func:`gaussian_mi` ``(rho, dim)``. Built as ``y = rho x + sqrt(1 - rho^2) e``."""
    if not -1.0 < rho < 1.0:
        raise ValueError(f"rho must lie in (-1, 1), got {rho}")
    x = rng.standard_normal((n, dim))
    y = rho * x + math.sqrt(1.0 - rho * rho) * rng.standard_normal((n, dim))
    return x, y


def mi_from_logits(joint_logits: Tensor | np.ndarray, prior_ratio: float = 1.0) -> float:
    """The estimator itself: ``mean(joint_logits) + log(prior_ratio)``.

    Args:
        joint_logits: ``[m]`` classifier logits ``log h / (1 - h)`` on held-out JOINT pairs.
        prior_ratio: ``p(C=0) / p(C=1)`` during training, i.e. negatives per positive (the
            appendix approximates it by the sample sizes ``n_{P_X P_Y} / n_{P_XY}``).
    """
    mean = float(torch.as_tensor(joint_logits, dtype=torch.float64).mean())
    return mean + math.log(prior_ratio)


@dataclass(frozen=True)
class ClassifierMIResult:
    """What :func:`classifier_mi_details` measured (all MI values in nats)."""

    mi: float
    """The appendix's estimate ``E_joint[log r + logit]`` on held-out joint pairs."""
    mi_dv: float
    """Donsker-Varadhan value of the same critic, ``E_joint[f] - log E_prod[exp f]`` with
    ``f = log r + logit``, on held-out pairs. With exact expectations it is a lower bound on the
    MI for any critic (this sample version is noisy, and biased upwards by the ``log`` of a
    sample mean); it equals ``mi`` when the density ratio is self-normalised
    (``ratio_mean == 1``)."""
    ratio_mean: float
    """``E_prod[exp f]`` on held-out product pairs: 1 for the true density ratio. Far from 1, the
    classifier is miscalibrated and ``mi`` is unreliable."""
    train_loss: float
    """Final training BCE (eq. 2 on the training pairs)."""
    heldout_loss: float
    """BCE on held-out pairs (one negative per positive per ratio unit)."""
    heldout_accuracy: float
    """Share of held-out pairs the classifier puts on the right side of ``logit = -log r``
    (the Bayes threshold), so chance level is ``max(1, r) / (1 + r)``."""


class _MLPHead(nn.Module):
    def __init__(self, dx: int, dy: int, hidden: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(dx + dy, hidden),
            nn.SiLU(),
            nn.Linear(hidden, hidden),
            nn.SiLU(),
            nn.Linear(hidden, 1),
        )

    def logits(self, x: Tensor, y: Tensor) -> Tensor:
        return self.net(torch.cat([x, y], dim=-1)).squeeze(-1)


class _QuadraticHead(nn.Module):
    def __init__(self, dx: int, dy: int) -> None:
        super().__init__()
        d = dx + dy
        # Zero init: training starts from "independent", logit 0 everywhere.
        self.q = nn.Parameter(torch.zeros(d, d))
        self.lin = nn.Linear(d, 1)
        nn.init.zeros_(self.lin.weight)
        nn.init.zeros_(self.lin.bias)

    def logits(self, x: Tensor, y: Tensor) -> Tensor:
        v = torch.cat([x, y], dim=-1)
        return ((v @ self.q) * v).sum(-1) + self.lin(v).squeeze(-1)


def _make_head(head: str, dx: int, dy: int, hidden: int) -> nn.Module:
    if head == "mlp":
        return _MLPHead(dx, dy, hidden)
    if head == "quadratic":
        return _QuadraticHead(dx, dy)
    if head in ("concat", "symmetric"):
        # The library's relational heads, so the notebook can show what they can and cannot do.
        if dx != dy:
            raise ValueError(f"head {head!r} needs dx == dy, got {dx} and {dy}")
        return make_relational_head(head, dx)  # type: ignore[arg-type]
    raise ValueError(f"unknown head {head!r}; allowed: {', '.join(HEADS)}")


def classifier_mi_details(
    x: np.ndarray | Tensor,
    y: np.ndarray | Tensor,
    n_neg_ratio: int = 1,
    epochs: int = 300,
    hidden: int = 32,
    seed: int = 0,
    head: str = "mlp",
    lr: float | None = None,
    heldout_frac: float = 0.3,
    num_threads: int | None = 1,
) -> ClassifierMIResult:
    """Estimate ``I(X; Y)`` with the probabilistic classifier of Tsai et al. (2020).

    Procedure (the appendix's, made concrete):

    1. Standardise each column (MI is invariant to that) and split the ``n`` pairs into a
       training part and a held-out part (``heldout_frac``).
    2. Each epoch, form the training batch: the joint pairs ``(x_i, y_i)`` labelled ``C = 1`` and
       ``n_neg_ratio`` sets of product pairs ``(x_i, y_pi(i))``, ``pi`` a fresh random
       permutation, labelled ``C = 0``. Fresh permutations act as data augmentation for the
       negatives; the positives are what the classifier can overfit.
    3. Minimise the BCE (eq. 2 / the appendix's relation loss with ``C`` as label), full batch,
       Adam. The class prior is then ``p(C=0) / p(C=1) = n_neg_ratio``.
    4. Return ``mean(logit h(x, y)) + log(n_neg_ratio)`` over HELD-OUT joint pairs; evaluating on
       the training positives would reward memorisation.

    Bias: the estimate is consistent (exact for the Bayes-optimal classifier) but not a bound.
    A classifier that has not learned the full density ratio underestimates (the extreme is the
    ``"concat"`` head, stuck near 0). An overfitted one is overconfident and can over- or
    underestimate on held-out data; ``ratio_mean`` exposes this. When the true MI is large the
    joint pairs live where product pairs are exponentially rare (``e^{-I}``), so the classifier
    sees too few informative negatives and the estimate falls short; more negatives
    (``n_neg_ratio``) and more samples help. For a few nats and a few thousand samples it is
    accurate to about 0.1 nat.

    Args:
        x: ``[n, dx]`` (or ``[n]``).
        y: ``[n, dy]`` (or ``[n]``), paired row by row with ``x``.
        n_neg_ratio: product pairs per joint pair (``r`` above), >= 1.
        epochs: full-batch Adam steps.
        hidden: width of the ``"mlp"`` head.
        seed: seeds the split, the permutations and the head's initialisation (global torch and
            numpy random states are left untouched).
        head: one of :data:`HEADS`.
        lr: Adam learning rate; ``None`` picks the head's default from :data:`DEFAULT_LR` (the
            zero-initialised quadratic head needs large steps to reach logit slopes ~10).
        heldout_frac: share of the pairs kept for the estimate.
        num_threads: torch intra-op threads while fitting (restored afterwards); 1 by default
            because for a model this small, thread start-up costs more than it saves and
            oversubscribed CPUs slow it down several-fold. ``None`` leaves torch's setting.

    Returns:
        A :class:`ClassifierMIResult`.
    """
    xt = torch.as_tensor(np.asarray(x), dtype=torch.float32)
    yt = torch.as_tensor(np.asarray(y), dtype=torch.float32)
    xt = xt.unsqueeze(1) if xt.dim() == 1 else xt
    yt = yt.unsqueeze(1) if yt.dim() == 1 else yt
    if xt.dim() != 2 or yt.dim() != 2 or xt.shape[0] != yt.shape[0]:
        raise ValueError(f"need x [n, dx] and y [n, dy], got {tuple(xt.shape)}, {tuple(yt.shape)}")
    if n_neg_ratio < 1:
        raise ValueError(f"n_neg_ratio must be >= 1, got {n_neg_ratio}")
    n = xt.shape[0]
    n_held = int(round(heldout_frac * n))
    if not 2 <= n_held <= n - 2:
        raise ValueError(f"heldout_frac={heldout_frac} leaves no training or no held-out pairs")

    prev_threads = torch.get_num_threads()
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    try:
        return _fit(xt, yt, n_neg_ratio, epochs, hidden, seed, head, lr, n_held)
    finally:
        torch.set_num_threads(prev_threads)


def _fit(
    xt: Tensor,
    yt: Tensor,
    n_neg_ratio: int,
    epochs: int,
    hidden: int,
    seed: int,
    head: str,
    lr: float | None,
    n_held: int,
) -> ClassifierMIResult:
    """The body of :func:`classifier_mi_details` (``xt [n, dx]``, ``yt [n, dy]``)."""
    n = xt.shape[0]
    gen = torch.Generator().manual_seed(seed)
    order = torch.randperm(n, generator=gen)
    held, train = order[:n_held], order[n_held:]
    # Standardise with training statistics only, so held-out data plays no part in fitting.
    mx, sx = xt[train].mean(0), xt[train].std(0).clamp_min(1e-8)
    my, sy = yt[train].mean(0), yt[train].std(0).clamp_min(1e-8)
    xt, yt = (xt - mx) / sx, (yt - my) / sy
    x_tr, y_tr, x_ho, y_ho = xt[train], yt[train], xt[held], yt[held]
    n_tr = x_tr.shape[0]

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = _make_head(head, xt.shape[1], yt.shape[1], hidden)
    opt = torch.optim.Adam(model.parameters(), lr=DEFAULT_LR[head] if lr is None else lr)
    labels = torch.cat([torch.ones(n_tr), torch.zeros(n_neg_ratio * n_tr)])
    x_batch = x_tr.repeat(1 + n_neg_ratio, 1)
    loss = torch.tensor(float("nan"))
    for _ in range(epochs):
        perms = [torch.randperm(n_tr, generator=gen) for _ in range(n_neg_ratio)]
        y_batch = torch.cat([y_tr] + [y_tr[p] for p in perms])
        loss = F.binary_cross_entropy_with_logits(model.logits(x_batch, y_batch), labels)
        opt.zero_grad()
        loss.backward()
        opt.step()

    with torch.no_grad():
        joint = model.logits(x_ho, y_ho).double()
        # Several product pairings of the held-out set, for a less noisy normalisation check.
        prod = torch.cat(
            [model.logits(x_ho, y_ho[torch.randperm(n_held, generator=gen)]) for _ in range(8)]
        ).double()
        log_r = math.log(n_neg_ratio)
        mi = mi_from_logits(joint, n_neg_ratio)
        log_ratio_mean = float(torch.logsumexp(prod + log_r, 0) - math.log(prod.numel()))
        held_loss = float(
            (
                F.binary_cross_entropy_with_logits(joint, torch.ones_like(joint))
                + n_neg_ratio * F.binary_cross_entropy_with_logits(prod, torch.zeros_like(prod))
            )
            / (1 + n_neg_ratio)
        )
        acc_joint = float((joint > -log_r).double().mean())
        acc_prod = float((prod <= -log_r).double().mean())
        accuracy = (acc_joint + n_neg_ratio * acc_prod) / (1 + n_neg_ratio)
    return ClassifierMIResult(
        mi=mi,
        mi_dv=mi - log_ratio_mean,
        ratio_mean=math.exp(log_ratio_mean),
        train_loss=float(loss.detach()),
        heldout_loss=held_loss,
        heldout_accuracy=accuracy,
    )


def classifier_mi(
    x: np.ndarray | Tensor,
    y: np.ndarray | Tensor,
    n_neg_ratio: int = 1,
    epochs: int = 300,
    hidden: int = 32,
    seed: int = 0,
    head: str = "mlp",
    lr: float | None = None,
    heldout_frac: float = 0.3,
    num_threads: int | None = 1,
) -> float:
    """The MI estimate (nats) of :func:`classifier_mi_details`; same arguments."""
    return classifier_mi_details(
        x,
        y,
        n_neg_ratio=n_neg_ratio,
        epochs=epochs,
        hidden=hidden,
        seed=seed,
        head=head,
        lr=lr,
        heldout_frac=heldout_frac,
        num_threads=num_threads,
    ).mi
