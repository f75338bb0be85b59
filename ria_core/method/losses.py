"""Training losses: the PETS Gaussian objective, the (intervened) relation loss, the dist loss."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def gaussian_nll(mean: Tensor, log_var: Tensor, target: Tensor) -> Tensor:
    """The PETS objective: mean over all elements of ``(mean - target)^2 exp(-log_var) + log_var``.

    Per element this is ``2 * NLL - log(2 pi)``, with NLL the Gaussian negative log-likelihood
    ``0.5 * ((mean - target)^2 / var + log var + log 2 pi)``; so it has the same minimiser as
    eq. 1 (which writes the NLL) and twice its gradient.

    Args:
        mean: ``[..., d]`` (e.g. ``[E, N, d]``).
        log_var: same shape as ``mean``.
        target: broadcastable to ``mean`` (e.g. ``[E, N, d]`` or ``[N, d]``).

    Returns:
        A scalar. Averaged over the members too (PETS sums the per-member means).
    """
    if mean.shape != log_var.shape:
        raise ValueError(
            f"mean and log_var must have the same shape, got {tuple(mean.shape)} and "
            f"{tuple(log_var.shape)}"
        )
    try:
        shape = torch.broadcast_shapes(mean.shape, target.shape)
    except RuntimeError:
        shape = None
    if shape != mean.shape:
        raise ValueError(f"target {tuple(target.shape)} must broadcast to mean {tuple(mean.shape)}")
    return ((mean - target).square() * torch.exp(-log_var) + log_var).mean()


def _check_pair_matrix(x: Tensor, name: str, n: int | None = None) -> int:
    if x.dim() != 2 or x.shape[0] != x.shape[1] or (n is not None and x.shape[0] != n):
        want = "[N, N]" if n is None else f"[{n}, {n}]"
        raise ValueError(f"{name} must have shape {want}, got {tuple(x.shape)}")
    return x.shape[0]


def _off_diagonal(n: int, device: torch.device) -> Tensor:
    return ~torch.eye(n, dtype=torch.bool, device=device)


def relation_loss(logits: Tensor, same: Tensor, w: Tensor | None = None) -> Tensor:
    """The relation loss: eq. 2 (``w=None``) or the intervened eq. 6 (``w`` given).

    A binary cross-entropy on ``sigmoid(logits)`` with the soft target ``t = y + (1 - y) w``,
    y = 1 for same-trajectory pairs. Eq. 6's weight on ``log(1 - h)`` is ``(1 - y)(1 - w)``,
    which is exactly ``1 - t``, so eq. 6 is a plain BCE with target t. Computed with
    ``binary_cross_entropy_with_logits`` (stable for large ``|logits|``) and averaged over the
    N(N - 1) ordered pairs i != j.

    The diagonal (a context paired with itself) is EXCLUDED, as the paper's N(N - 1) normaliser
    says; the authors' code included it. Self-pairs are positive by definition and say nothing
    about how contexts relate.

    Args:
        logits: ``[N, N]``, ``logits[i, j]`` for the pair (z_i, z_j).
        same: ``[N, N]`` bool, True where i and j come from the same trajectory.
        w: ``[N, N]`` similarities in [0, 1] (from
            :func:`~ria_core.method.intervention.similarity_weights`), or None. Detached here too:
            the paper treats w as a constant.

    Returns:
        A scalar.
    """
    n = _check_pair_matrix(logits, "logits")
    _check_pair_matrix(same, "same", n)
    if same.dtype != torch.bool:
        raise TypeError(f"same must be a bool tensor, got {same.dtype}")
    if n < 2:
        raise ValueError(f"relation_loss needs N >= 2 contexts, got N={n}")
    y = same.to(logits.dtype)
    if w is None:
        target = y
    else:
        _check_pair_matrix(w, "w", n)
        target = y + (1.0 - y) * w.detach().to(logits.dtype)
    bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    mask = _off_diagonal(n, logits.device)
    return torch.where(mask, bce, torch.zeros_like(bce)).sum() / (n * (n - 1))


def dist_loss(d: Tensor, same: Tensor) -> Tensor:
    """The dist loss: the mean ACDE over same-trajectory pairs i != j.

    Minimising it pulls contexts from one trajectory to the same causal effect (Sec. 3.4);
    gradients reach both the model and the encoder through ``d``.

    Args:
        d: ``[N, N]`` ACDE distances (from :func:`~ria_core.method.intervention.acde`).
        same: ``[N, N]`` bool, True where i and j come from the same trajectory.

    Returns:
        A scalar; 0 (still attached to ``d``'s graph) when the batch has no such pair.
    """
    n = _check_pair_matrix(d, "d")
    _check_pair_matrix(same, "same", n)
    if same.dtype != torch.bool:
        raise TypeError(f"same must be a bool tensor, got {same.dtype}")
    mask = same & _off_diagonal(n, d.device)
    # No branch on mask.any(): it would force a device sync on GPU.
    total = torch.where(mask, d, torch.zeros_like(d)).sum()
    return total / mask.sum().clamp_min(1).to(d.dtype)
