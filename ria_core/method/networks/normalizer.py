"""Per-dimension standardisation of model inputs and targets."""

from __future__ import annotations

import torch
from torch import Tensor, nn


class Normalizer(nn.Module):
    """Standardise each of ``dim`` features to zero mean and unit standard deviation.

    ``mean`` and ``std`` are buffers, so they move with ``.to(device)`` and are saved in the
    ``state_dict`` beside the model they serve. Before :meth:`fit` they are 0 and 1 (identity).

    Every method works on tensors of shape ``[..., dim]`` (any leading dims).

    Args:
        dim: number of features (size of the last dim).
        eps: a fitted standard deviation below ``eps`` is replaced by 1 (not by ``eps``): a
            constant column (e.g. a zero-filled history slot, or a joint that never moves in the
            data so far) is then only shifted by its mean, to 0, instead of being divided by a
            tiny number and blowing up whatever varies there later.
    """

    mean: Tensor
    std: Tensor

    def __init__(self, dim: int, eps: float = 1e-6) -> None:
        super().__init__()
        if dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        self.dim = dim
        self.eps = eps
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def _check(self, x: Tensor, name: str) -> None:
        if x.shape[-1:] != (self.dim,):
            raise ValueError(f"{name} must have shape [..., {self.dim}], got {tuple(x.shape)}")

    @torch.no_grad()
    def fit(self, x: Tensor) -> Normalizer:
        """Set ``mean`` and ``std`` from data.

        Args:
            x: ``[..., dim]`` samples (all leading dims are pooled); a numpy array also works.

        Returns:
            ``self``, so that ``Normalizer(d).fit(x)`` reads naturally.
        """
        x = torch.as_tensor(x, dtype=self.mean.dtype, device=self.mean.device)
        self._check(x, "x")
        x = x.reshape(-1, self.dim)
        if x.shape[0] == 0:
            raise ValueError("cannot fit a Normalizer on zero samples")
        mean = x.mean(dim=0)
        # Population std (correction=0): defined for a single sample too (then 0, hence 1 below).
        std = x.std(dim=0, correction=0)
        std = torch.where(std < self.eps, torch.ones_like(std), std)
        self.mean.copy_(mean)
        self.std.copy_(std)
        return self

    def normalize(self, x: Tensor) -> Tensor:
        """``[..., dim] -> [..., dim]``: ``(x - mean) / std``."""
        self._check(x, "x")
        return (x - self.mean) / self.std

    def denormalize(self, y: Tensor) -> Tensor:
        """``[..., dim] -> [..., dim]``: the inverse of :meth:`normalize`, ``y * std + mean``."""
        self._check(y, "y")
        return y * self.std + self.mean

    def forward(self, x: Tensor) -> Tensor:
        """Same as :meth:`normalize`."""
        return self.normalize(x)

    def extra_repr(self) -> str:
        return f"dim={self.dim}, eps={self.eps}"
