"""The multi-head probabilistic ensemble of TMCL (Seo et al. 2020, "Trajectory-wise Multiple
Choice Learning").

Every one of the E members has a shared trunk and H prediction heads. The trunk sees only x (the
normalised ``[obs, act]``); each head takes ``[features, z]`` (the context enters at the head,
like the ``"late"`` injection of :class:`~ria_core.method.networks.GaussianEnsemble`) through one
hidden layer and an output layer that gives the mean and the soft-bounded log-variance. Training
(:mod:`ria_core.method.tmcl`) lets only the best head of each trajectory segment learn from it, so
the heads specialise to groups of environments.

Shapes use E = ensemble size, H = heads, N = rows per member.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ria_core.method.networks.ensemble import EnsembleLinear, ProbabilisticEnsemble

MEAN_HEAD = -1
"""Head index meaning "the mean over heads" (see :meth:`MultiHeadGaussianEnsemble.forward`)."""


class MultiHeadGaussianEnsemble(ProbabilisticEnsemble):
    """E Gaussian MLPs, each with a shared trunk and H heads: f_h(x, z) -> (mean, log_var).

    Member e, head h::

        features = trunk_e(x)                          # n_hidden - 1 swish layers, x only
        hidden   = swish(W1_eh [features; z] + b1_eh)  # the head's hidden layer
        mean, raw = W2_eh hidden + b2_eh

    and ``log_var`` is ``raw`` soft-clamped between learnable per-output-dim bounds shared by all
    members and heads, exactly as in :class:`~ria_core.method.networks.GaussianEnsemble` (both
    inherit the bounds and PETS' regulariser from
    :class:`~ria_core.method.networks.ensemble.ProbabilisticEnsemble`). With ``n_hidden = 1`` the
    trunk is empty and the heads see ``[x; z]``. Every path from x to the output has ``n_hidden``
    hidden layers, as the single-head model with the same ``n_hidden``.

    The E x H heads are one :class:`~ria_core.method.networks.EnsembleLinear` of ``E * H`` slices
    (slice ``e * H + h`` is member e's head h), so all heads run in one batched matmul.

    Args:
        in_dim: size of x (normalised obs and act, concatenated).
        out_dim: size of the target (the normalised state difference).
        z_dim: size of z (0: no context; the heads then see the features only).
        n_heads: H (3 in TMCL).
        ensemble_size: E.
        hidden_dim: width of every hidden layer.
        n_hidden: hidden layers on each path: ``n_hidden - 1`` in the trunk plus one per head.
        weight_decay: L2 coefficients, one float for all layers or one per linear layer of a
            path (``n_hidden + 1`` values: the trunk's, the head's hidden layer, the output
            layer); ``None`` gives :func:`~ria_core.method.networks.pets_weight_decay`.
        max_log_var: initial upper log-variance bound.
        min_log_var: initial lower log-variance bound.
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int,
        z_dim: int = 0,
        n_heads: int = 3,
        ensemble_size: int = 5,
        hidden_dim: int = 200,
        n_hidden: int = 4,
        weight_decay: float | Sequence[float] | None = None,
        max_log_var: float = 0.5,
        min_log_var: float = -10.0,
    ) -> None:
        super().__init__()
        if min(in_dim, out_dim, n_heads, ensemble_size, hidden_dim, n_hidden) < 1 or z_dim < 0:
            raise ValueError(
                "need in_dim, out_dim, n_heads, ensemble_size, hidden_dim, n_hidden >= 1 and "
                f"z_dim >= 0, got in_dim={in_dim}, out_dim={out_dim}, n_heads={n_heads}, "
                f"ensemble_size={ensemble_size}, hidden_dim={hidden_dim}, n_hidden={n_hidden}, "
                f"z_dim={z_dim}"
            )
        self.in_dim = in_dim
        self.out_dim = out_dim
        self.z_dim = z_dim
        self.n_heads = n_heads
        self.ensemble_size = ensemble_size
        self.hidden_dim = hidden_dim
        self.n_hidden = n_hidden

        self.trunk = nn.ModuleList(
            EnsembleLinear(ensemble_size, in_dim if i == 0 else hidden_dim, hidden_dim)
            for i in range(n_hidden - 1)
        )
        feature_dim = hidden_dim if n_hidden > 1 else in_dim
        n_slices = ensemble_size * n_heads
        self.head_hidden = EnsembleLinear(n_slices, feature_dim + z_dim, hidden_dim)
        self.head_output = EnsembleLinear(n_slices, hidden_dim, 2 * out_dim)
        self.init_log_var_bounds(out_dim, max_log_var, min_log_var, weight_decay, n_hidden + 1)

    # -- helpers ------------------------------------------------------------------------------

    def _check(self, t: Tensor, dim: int, name: str) -> None:
        if t.dim() != 3 or t.shape[0] != self.ensemble_size or t.shape[-1] != dim:
            raise ValueError(
                f"{name} must have shape [E={self.ensemble_size}, N, {dim}], got {tuple(t.shape)}"
            )

    def _head_input(self, x: Tensor, z: Tensor | None) -> Tensor:
        """``x [E, N, in], z [E, N, dz] -> [E, N, features + dz]``."""
        self._check(x, self.in_dim, "x")
        h = x
        for layer in self.trunk:
            h = F.silu(layer(h))
        if self.z_dim == 0:
            return h
        if z is None:
            raise ValueError(f"z_dim={self.z_dim} needs z, got None")
        self._check(z, self.z_dim, "z")
        if z.shape[1] != x.shape[1]:
            raise ValueError(
                f"x and z need the same rows, got x {tuple(x.shape)}, z {tuple(z.shape)}"
            )
        return torch.cat([h, z], dim=-1)

    def _run_heads(self, h: Tensor, slices: Tensor | None) -> tuple[Tensor, Tensor]:
        """Head layers on ``h [M, N, f]`` (``slices``: which of the E*H heads, None: all)."""
        out = self.head_output(F.silu(self.head_hidden(h, slices)), slices)
        mean, raw_log_var = out.chunk(2, dim=-1)
        return mean, self.bound_log_var(raw_log_var)

    # -- public API ---------------------------------------------------------------------------

    def forward_all(self, x: Tensor, z: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Every head's Gaussian of the (normalised) state difference.

        Args:
            x: ``[E, N, in_dim]``; member e sees ``x[e]``.
            z: ``[E, N, z_dim]`` (required unless ``z_dim == 0``).

        Returns:
            mean: ``[E, H, N, out_dim]``.
            log_var: ``[E, H, N, out_dim]``, soft-bounded.
        """
        h = self._head_input(x, z)
        n_members, n_rows, width = h.shape
        # Each head needs its own copy of the rows: slice e*H + h of the head layers reads them.
        h = h.unsqueeze(1).expand(-1, self.n_heads, -1, -1).reshape(-1, n_rows, width)
        mean, log_var = self._run_heads(h, None)
        shape = (n_members, self.n_heads, n_rows, self.out_dim)
        return mean.reshape(shape), log_var.reshape(shape)

    def forward(
        self, x: Tensor, z: Tensor | None = None, head: Tensor | int | None = None
    ) -> tuple[Tensor, Tensor]:
        """One Gaussian per row: the chosen head's, or the mean over heads.

        The "mean over heads" (``head=None``, or :data:`MEAN_HEAD` = -1 in a row of ``head``)
        is the moment-matched Gaussian of the equal-weight mixture of the H heads::

            mean    = (1/H) sum_h mean_h
            var     = (1/H) sum_h var_h + (1/H) sum_h (mean_h - mean)^2

        (law of total variance). Averaging the means is the prediction with the least expected
        squared error when each head is equally likely to be the right one; the variance keeps
        both the heads' own noise and their disagreement, so a sampled rollout is not
        over-confident where the heads disagree (averaging the variances alone would drop the
        disagreement). This log-variance can exceed ``max_log_var`` (the spread of the means is
        not bounded).

        Args:
            x: ``[E, N, in_dim]``.
            z: ``[E, N, z_dim]`` (required unless ``z_dim == 0``).
            head: ``[N]`` integer head per row (values in ``0..H-1``, or -1 for the mean over
                heads), one int for all rows, or None (the mean over heads for all rows).

        Returns:
            mean, log_var: ``[E, N, out_dim]``.
        """
        if isinstance(head, int):
            if not 0 <= head < self.n_heads:
                raise ValueError(f"head must be in 0..{self.n_heads - 1}, got {head}")
            # Only the chosen head runs: the planner calls this on many rows.
            h = self._head_input(x, z)
            slices = torch.arange(self.ensemble_size, device=h.device) * self.n_heads + head
            return self._run_heads(h, slices)

        mean_all, log_var_all = self.forward_all(x, z)
        mix_mean, mix_log_var = mixture_moments(mean_all, log_var_all)
        if head is None:
            return mix_mean, mix_log_var
        if head.shape != (x.shape[1],) or head.dtype.is_floating_point:
            raise ValueError(
                f"head must be an integer tensor [N={x.shape[1]}], got "
                f"{tuple(head.shape)} {head.dtype}"
            )
        if ((head < MEAN_HEAD) | (head >= self.n_heads)).any():
            raise ValueError(f"head values must be in -1..{self.n_heads - 1}")
        index = head.clamp_min(0).long()
        index = index.view(1, 1, -1, 1).expand(self.ensemble_size, 1, -1, self.out_dim)
        mean = mean_all.gather(1, index).squeeze(1)
        log_var = log_var_all.gather(1, index).squeeze(1)
        use_mix = (head == MEAN_HEAD).view(1, -1, 1)
        return torch.where(use_mix, mix_mean, mean), torch.where(use_mix, mix_log_var, log_var)

    def decayed_layers(self) -> list[EnsembleLinear]:
        """The trunk layers, the heads' hidden layers and their output layers: coefficient l
        of a path applies to every head's copy of that layer."""
        return [*self.trunk, self.head_hidden, self.head_output]

    def extra_repr(self) -> str:
        return (
            f"in_dim={self.in_dim}, out_dim={self.out_dim}, z_dim={self.z_dim}, "
            f"n_heads={self.n_heads}, weight_decay={self.weight_decay}"
        )


def mixture_moments(mean_all: Tensor, log_var_all: Tensor) -> tuple[Tensor, Tensor]:
    """Moment-matched Gaussian of the equal-weight mixture over the head dim.

    Args:
        mean_all: ``[E, H, N, d]``.
        log_var_all: ``[E, H, N, d]``.

    Returns:
        mean, log_var: ``[E, N, d]``; ``mean`` is the average of the heads' means, ``var`` the
        average of their variances plus the (population) variance of their means.
    """
    mean = mean_all.mean(dim=1)
    var = log_var_all.exp().mean(dim=1) + (mean_all - mean.unsqueeze(1)).square().mean(dim=1)
    return mean, var.log()
