"""Relational heads h: a logit for every ordered pair (z_i, z_j) of a batch of contexts.

``sigmoid(logits[i, j])`` is the head's probability that z_i and z_j come from the same
trajectory (eq. 2) or environment (eq. 6). Both heads give all B x B logits at once, without
building the B^2 concatenations ``[z_i; z_j]``.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

HeadKind = Literal["concat", "symmetric"]
HEAD_KINDS: tuple[str, ...] = ("concat", "symmetric")


def _check_z(z: Tensor, z_dim: int) -> None:
    if z.dim() != 2 or z.shape[1] != z_dim:
        raise ValueError(f"z must have shape [B, {z_dim}], got {tuple(z.shape)}")


class ConcatRelationalHead(nn.Module):
    """The paper's head: one linear layer on the concatenation ``[z_i; z_j]``.

    See the paper's Appendix, "Network Details".
    Splitting the weight as ``[w1; w2]`` gives ``logits[i, j] = w1 . z_i + w2 . z_j + c``, so the
    B x B grid is an outer sum of two ``[B]`` vectors: O(B dz) work instead of O(B^2 dz).

    Limitation: the logit is additive, ``u(z_i) + v(z_j)``, so it cannot express similarity. For
    any two contexts a != b, ``logit(a, a) + logit(b, b) == logit(a, b) + logit(b, a)`` (both
    equal ``u(a) + v(a) + u(b) + v(b)``); the two "same" pairs can therefore never both score
    above a threshold that both "different" pairs fall below. The head can only rank contexts
    along one direction, and the encoder has to place clusters so that this ranking happens to
    fit. :class:`SymmetricRelationalHead` does not have this limit.

    Args:
        z_dim: size of z.
    """

    def __init__(self, z_dim: int) -> None:
        super().__init__()
        self.z_dim = z_dim
        self.linear = nn.Linear(2 * z_dim, 1)

    def logits(self, z_i: Tensor, z_j: Tensor) -> Tensor:
        """Logits of explicit pairs: ``z_i, z_j [..., z_dim] -> [...]``."""
        return self.linear(torch.cat([z_i, z_j], dim=-1)).squeeze(-1)

    def pairwise_logits(self, z: Tensor) -> Tensor:
        """``z [B, z_dim] -> logits [B, B]`` with ``logits[i, j] = h([z_i; z_j])``."""
        _check_z(z, self.z_dim)
        w = self.linear.weight[0]  # [2 dz]
        u = z @ w[: self.z_dim]  # [B], the z_i part
        v = z @ w[self.z_dim :]  # [B], the z_j part
        return u.unsqueeze(1) + v.unsqueeze(0) + self.linear.bias

    def forward(self, z: Tensor) -> Tensor:
        """Same as :meth:`pairwise_logits`."""
        return self.pairwise_logits(z)


class SymmetricRelationalHead(nn.Module):
    """A head that can express similarity: ``logits[i, j] = b - softplus(s) ||P z_i - P z_j||^2``.

    ``P`` is a learned linear projection (``[proj_dim, z_dim]``, no bias), ``s`` and ``b`` learned
    scalars; ``softplus(s) > 0`` keeps the logit falling with distance. The logit is symmetric in
    (i, j) by construction and largest (``b``) for identical contexts, so "same" can mean "close".
    Initialised with ``softplus(s) = 1`` and ``b = 0``.

    Args:
        z_dim: size of z.
        proj_dim: rows of ``P`` (default ``z_dim``).
    """

    def __init__(self, z_dim: int, proj_dim: int | None = None) -> None:
        super().__init__()
        self.z_dim = z_dim
        self.proj_dim = z_dim if proj_dim is None else proj_dim
        self.proj = nn.Linear(z_dim, self.proj_dim, bias=False)
        self.raw_scale = nn.Parameter(torch.tensor(math.log(math.e - 1.0)))  # softplus -> 1
        self.bias = nn.Parameter(torch.tensor(0.0))

    def _logits_from_sq_dist(self, sq_dist: Tensor) -> Tensor:
        return self.bias - F.softplus(self.raw_scale) * sq_dist

    def logits(self, z_i: Tensor, z_j: Tensor) -> Tensor:
        """Logits of explicit pairs: ``z_i, z_j [..., z_dim] -> [...]``."""
        diff = self.proj(z_i) - self.proj(z_j)
        return self._logits_from_sq_dist(diff.square().sum(-1))

    def pairwise_logits(self, z: Tensor) -> Tensor:
        """``z [B, z_dim] -> logits [B, B]``, symmetric, with the diagonal equal to ``b``."""
        _check_z(z, self.z_dim)
        p = self.proj(z)  # [B, proj_dim]
        # Explicit differences ([B, B, proj_dim], small) rather than the |a|^2 + |b|^2 - 2ab
        # expansion: exactly symmetric, exactly 0 on the diagonal, no cancellation error.
        sq_dist = (p.unsqueeze(1) - p.unsqueeze(0)).square().sum(-1)
        return self._logits_from_sq_dist(sq_dist)

    def forward(self, z: Tensor) -> Tensor:
        """Same as :meth:`pairwise_logits`."""
        return self.pairwise_logits(z)


def make_relational_head(kind: HeadKind, z_dim: int, **kwargs: object) -> nn.Module:
    """Build a relational head by name.

    Args:
        kind: ``"concat"`` (the paper's) or ``"symmetric"`` (ours).
        z_dim: size of z.
        **kwargs: passed on (e.g. ``proj_dim`` for ``"symmetric"``).
    """
    if kind == "concat":
        return ConcatRelationalHead(z_dim, **kwargs)
    if kind == "symmetric":
        return SymmetricRelationalHead(z_dim, **kwargs)
    raise ValueError(
        f"unknown relational head kind {kind!r}; allowed: {', '.join(map(repr, HEAD_KINDS))}"
    )
