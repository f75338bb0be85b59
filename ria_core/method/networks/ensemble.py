"""The probabilistic ensemble dynamics model f (PETS style), optionally conditioned on a context z.

Shapes use E = ensemble size, N = rows per member, S = states, B = contexts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

ZInjection = Literal["input", "late", "none"]
Z_INJECTIONS: tuple[str, ...] = ("input", "late", "none")

PETS_WEIGHT_DECAY: tuple[float, ...] = (2.5e-5, 5e-5, 7.5e-5, 7.5e-5, 1e-4)
"""PETS' L2 coefficients for its 4 hidden layers + output layer (HalfCheetah config of
Chua et al. 2018, reused by the CaDM/TMCL/RIA code bases)."""


def pets_weight_decay(n_layers: int) -> tuple[float, ...]:
    """PETS' per-layer L2 coefficients, extended to any depth.

    Exactly :data:`PETS_WEIGHT_DECAY` for 5 linear layers (4 hidden + output). Other depths keep
    its shape: 2.5e-5 on the first layer, 5e-5 on the second, 7.5e-5 on further hidden layers and
    1e-4 on the output layer (the extension is ours; PETS only defines depth 5).

    Args:
        n_layers: number of linear layers, ``n_hidden + 1`` (>= 2).
    """
    if n_layers < 2:
        raise ValueError(f"n_layers must be >= 2 (one hidden + output), got {n_layers}")
    middle = (5e-5,) + (7.5e-5,) * (n_layers - 3) if n_layers >= 3 else ()
    return (2.5e-5, *middle, 1e-4)


def resolve_weight_decay(
    weight_decay: float | Sequence[float] | None, n_layers: int
) -> tuple[float, ...]:
    """One L2 coefficient per linear layer: PETS' defaults (None), one value for all, or a list.

    Raises ValueError when the list has the wrong length or a coefficient is negative.
    """
    if weight_decay is None:
        decay = pets_weight_decay(n_layers)
    elif isinstance(weight_decay, (int, float)):
        decay = (float(weight_decay),) * n_layers
    else:
        decay = tuple(float(c) for c in weight_decay)
        if len(decay) != n_layers:
            raise ValueError(
                f"weight_decay needs one value per linear layer (n_hidden + 1 = {n_layers}), "
                f"got {len(decay)}: {decay}"
            )
    if any(c < 0 for c in decay):
        raise ValueError(f"weight_decay coefficients must be >= 0, got {decay}")
    return decay


def pets_regularization(
    layers: Sequence[EnsembleLinear],
    weight_decay: Sequence[float],
    max_log_var: Tensor,
    min_log_var: Tensor,
) -> Tensor:
    """PETS' extra loss terms, a scalar: ``sum_l weight_decay[l] * ||W_l||^2 / 2`` over the
    layers' weights (not biases; the ``/ 2`` is TensorFlow's ``l2_loss``, as in PETS) plus
    ``0.01 * sum(max_log_var - min_log_var)``."""
    decay = sum(
        c * 0.5 * layer.weight.square().sum() for c, layer in zip(weight_decay, layers, strict=True)
    )
    return decay + 0.01 * (max_log_var - min_log_var).sum()


class EnsembleLinear(nn.Module):
    """E independent linear layers applied in one batched matmul.

    Weights are ``[E, in_dim, out_dim]`` and biases ``[E, 1, out_dim]``. Initialisation follows
    PETS (and mbrl-lib): weights from a normal with std ``1 / (2 sqrt(in_dim))`` truncated at two
    std, biases 0. Each member's slice is drawn separately, so members start different.

    Args:
        ensemble_size: E.
        in_dim: input features per member.
        out_dim: output features per member.
    """

    def __init__(self, ensemble_size: int, in_dim: int, out_dim: int) -> None:
        super().__init__()
        if ensemble_size < 1 or in_dim < 1 or out_dim < 1:
            raise ValueError(
                f"ensemble_size, in_dim and out_dim must be >= 1, got "
                f"{ensemble_size}, {in_dim}, {out_dim}"
            )
        self.ensemble_size = ensemble_size
        self.in_dim = in_dim
        self.out_dim = out_dim
        self.weight = nn.Parameter(torch.empty(ensemble_size, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(ensemble_size, 1, out_dim))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        std = 1.0 / (2.0 * math.sqrt(self.in_dim))
        nn.init.trunc_normal_(self.weight, std=std, a=-2.0 * std, b=2.0 * std)
        nn.init.zeros_(self.bias)

    def forward(self, x: Tensor, members: Tensor | None = None) -> Tensor:
        """``[E, ..., in_dim] -> [E, ..., out_dim]``, member e applied to ``x[e]``.

        With ``members`` (``[M]`` member indices) only those members run: ``x`` is then
        ``[M, ..., in_dim]`` and row block m goes through member ``members[m]``.
        """
        n = self.ensemble_size if members is None else len(members)
        if x.dim() < 2 or x.shape[0] != n or x.shape[-1] != self.in_dim:
            raise ValueError(f"x must have shape [{n}, ..., {self.in_dim}], got {tuple(x.shape)}")
        weight = self.weight if members is None else self.weight[members]
        bias = self.bias if members is None else self.bias[members]
        lead = x.shape[1:-1]
        out = torch.baddbmm(bias, x.reshape(n, -1, self.in_dim), weight)
        return out.reshape(n, *lead, self.out_dim)

    def extra_repr(self) -> str:
        return f"ensemble_size={self.ensemble_size}, in_dim={self.in_dim}, out_dim={self.out_dim}"


class ProbabilisticEnsemble(nn.Module):
    """What every ensemble of f shares: the soft log-variance bounds and PETS' regulariser.

    A subclass builds its layers, calls :meth:`init_log_var_bounds`, and says which linear
    layers the weight decay covers (:meth:`decayed_layers`). The bounds are learnable
    per-output-dim parameters shared by all members (and heads); the log-variance is
    soft-clamped between them as in PETS::

        log_var = max_log_var - softplus(max_log_var - raw)
        log_var = min_log_var + softplus(log_var - min_log_var)

    so ``min_log_var < log_var < min_log_var + softplus(max_log_var - min_log_var)`` (the upper
    end exceeds ``max_log_var`` by at most ``log(1 + exp(min - max))``, about 3e-5 at init).
    :meth:`regularization` pulls the bounds together, which keeps them tight around the data.
    """

    max_log_var: nn.Parameter
    min_log_var: nn.Parameter
    weight_decay: tuple[float, ...]
    """One L2 coefficient per linear layer of a path (see :func:`resolve_weight_decay`)."""

    def init_log_var_bounds(
        self,
        out_dim: int,
        max_log_var: float,
        min_log_var: float,
        weight_decay: float | Sequence[float] | None,
        n_layers: int,
    ) -> None:
        """Create the bounds ``[out_dim]`` and resolve the weight decay of ``n_layers`` layers."""
        if not min_log_var < max_log_var:
            raise ValueError(f"need min_log_var < max_log_var, got {min_log_var}, {max_log_var}")
        self.max_log_var = nn.Parameter(torch.full((out_dim,), float(max_log_var)))
        self.min_log_var = nn.Parameter(torch.full((out_dim,), float(min_log_var)))
        self.weight_decay = resolve_weight_decay(weight_decay, n_layers)

    def bound_log_var(self, raw: Tensor) -> Tensor:
        """``raw [..., out_dim]`` -> the soft-bounded log-variance (class docstring)."""
        log_var = self.max_log_var - F.softplus(self.max_log_var - raw)
        return self.min_log_var + F.softplus(log_var - self.min_log_var)

    def decayed_layers(self) -> list[EnsembleLinear]:
        """The linear layers of one path, input to output, one per ``weight_decay`` entry."""
        raise NotImplementedError

    def regularization(self) -> Tensor:
        """PETS' extra loss terms, a scalar.

        ``sum_l weight_decay[l] * ||W_l||^2 / 2`` over the weights of :meth:`decayed_layers`
        (not biases; the ``/ 2`` is TensorFlow's ``l2_loss``, as in PETS) plus ``0.01 *
        sum(max_log_var - min_log_var)``. PETS adds these to the NLL SUMMED over members; with
        a NLL averaged over members (as :func:`ria_core.method.losses.gaussian_nll`) they weigh E
        times more.
        """
        return pets_regularization(
            self.decayed_layers(), self.weight_decay, self.max_log_var, self.min_log_var
        )


class GaussianEnsemble(ProbabilisticEnsemble):
    """An ensemble of E Gaussian MLPs: f(x, z) -> (mean, log_var) of the next-state difference.

    Inputs and targets are expected normalised (see :class:`~ria_core.method.networks.Normalizer`);
    the model itself does no scaling. Hidden layers use swish (SiLU). The log-variance is
    soft-clamped between learnable bounds, and PETS' regulariser applies, as
    :class:`ProbabilisticEnsemble` says.

    Where the context z enters (``z_injection``):

    * ``"late"`` (the released RIA default): z is concatenated to the input of the LAST hidden
      layer; the first ``n_hidden - 1`` layers see only x.
    * ``"input"`` (CaDM): z is concatenated to x at the first layer.
    * ``"none"`` (PETS): no context; ``z_dim`` is set to 0 and any z passed is ignored.
      ``z_dim=0`` also selects ``"none"``.

    Why ``"late"`` is cheaper for the intervention: the ACDE needs the mean for every
    (state i, context j) pair of a batch, S x B of them. With late injection the shared trunk
    (the first ``n_hidden - 1`` layers) runs once per state, S rows, and only the last hidden
    layer and the output layer run per pair. Even the last hidden layer need not run per pair:
    its pre-activation splits as ``W_h h_i + W_z z_j + b``, so the S x B grid is a broadcast add of
    an ``[S, 1, H]`` and a ``[1, B, H]`` tensor, and only the output layer's matmul runs on S x B
    rows (see :meth:`pairwise_mean`). With input injection every layer runs on S x B rows.

    Args:
        in_dim: size of x (normalised obs and act, concatenated).
        out_dim: size of the target (the normalised state difference).
        z_dim: size of z (0 means no context).
        ensemble_size: E (5 in PETS/RIA).
        hidden_dim: width of each hidden layer (200).
        n_hidden: number of hidden layers (4).
        z_injection: ``"late"``, ``"input"`` or ``"none"``, see above.
        weight_decay: L2 coefficients, one float for all layers or one per linear layer
            (``n_hidden + 1`` values); ``None`` gives :func:`pets_weight_decay`.
        max_log_var: initial upper log-variance bound (0.5, as PETS).
        min_log_var: initial lower log-variance bound (-10, as PETS).
    """

    def __init__(
        self,
        in_dim: int,
        out_dim: int,
        z_dim: int = 0,
        ensemble_size: int = 5,
        hidden_dim: int = 200,
        n_hidden: int = 4,
        z_injection: ZInjection = "late",
        weight_decay: float | Sequence[float] | None = None,
        max_log_var: float = 0.5,
        min_log_var: float = -10.0,
    ) -> None:
        super().__init__()
        if z_injection not in Z_INJECTIONS:
            raise ValueError(
                f"z_injection must be one of {', '.join(map(repr, Z_INJECTIONS))}, "
                f"got {z_injection!r}"
            )
        if in_dim < 1 or out_dim < 1 or z_dim < 0 or hidden_dim < 1 or n_hidden < 1:
            raise ValueError(
                "need in_dim, out_dim, hidden_dim, n_hidden >= 1 and z_dim >= 0, got "
                f"in_dim={in_dim}, out_dim={out_dim}, hidden_dim={hidden_dim}, "
                f"n_hidden={n_hidden}, z_dim={z_dim}"
            )
        if z_injection == "none" or z_dim == 0:
            z_injection, z_dim = "none", 0
        self.in_dim = in_dim
        self.out_dim = out_dim
        self.z_dim = z_dim
        self.ensemble_size = ensemble_size
        self.hidden_dim = hidden_dim
        self.n_hidden = n_hidden
        self.z_injection: ZInjection = z_injection
        # Index of the hidden layer whose input gets z appended (None: no context).
        self._z_layer: int | None = {"input": 0, "late": n_hidden - 1, "none": None}[z_injection]

        layers = []
        for i in range(n_hidden):
            layer_in = in_dim if i == 0 else hidden_dim
            if i == self._z_layer:
                layer_in += z_dim
            layers.append(EnsembleLinear(ensemble_size, layer_in, hidden_dim))
        self.hidden_layers = nn.ModuleList(layers)
        self.output_layer = EnsembleLinear(ensemble_size, hidden_dim, 2 * out_dim)
        self.init_log_var_bounds(out_dim, max_log_var, min_log_var, weight_decay, n_hidden + 1)

    # -- helpers ------------------------------------------------------------------------------

    def _check(self, t: Tensor, dim: int, name: str, rows: str) -> None:
        if t.dim() != 3 or t.shape[0] != self.ensemble_size or t.shape[-1] != dim:
            raise ValueError(
                f"{name} must have shape [E={self.ensemble_size}, {rows}, {dim}], "
                f"got {tuple(t.shape)}"
            )

    # -- public API ---------------------------------------------------------------------------

    def forward(self, x: Tensor, z: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Predict the Gaussian of the (normalised) state difference, member by member.

        Args:
            x: ``[E, N, in_dim]``; member e sees ``x[e]`` (expand a shared ``[N, in_dim]`` batch
                with ``x.expand(E, -1, -1)``, which copies nothing).
            z: ``[E, N, z_dim]``, the context of each row; required unless ``z_injection`` is
                ``"none"`` (then ignored).

        Returns:
            mean: ``[E, N, out_dim]``.
            log_var: ``[E, N, out_dim]``, soft-bounded (see the class docstring).
        """
        self._check(x, self.in_dim, "x", "N")
        if self._z_layer is not None:
            if z is None:
                raise ValueError(f"z_injection={self.z_injection!r} needs z, got None")
            self._check(z, self.z_dim, "z", "N")
            if z.shape[1] != x.shape[1]:
                raise ValueError(
                    f"x and z need the same rows, got x {tuple(x.shape)}, z {tuple(z.shape)}"
                )
        h = x
        for i, layer in enumerate(self.hidden_layers):
            if i == self._z_layer:
                # Under autocast h is bfloat16; a float32 z would promote the copy to float32.
                h = torch.cat([h, z.to(h.dtype)], dim=-1)
            h = F.silu(layer(h))
        mean, raw_log_var = self.output_layer(h).chunk(2, dim=-1)
        return mean, self.bound_log_var(raw_log_var)

    def pairwise_mean(self, x: Tensor, z: Tensor, members: Tensor | None = None) -> Tensor:
        """The predicted mean for every (state i, context j) combination.

        ``out[e, i, j] == forward(x, z)[0][e, n]`` for a row n holding ``x[e, i]`` and
        ``z[e, j]``. This is what the intervention (ACDE) needs.

        Cost: for ``"late"`` the trunk runs on S rows and the last hidden layer's pre-activation
        is a broadcast add ``[E, S, 1, H] + [E, 1, B, H]``; the output layer (its mean half only)
        runs on S x B rows. For ``"input"`` the pairs are tiled and passed through
        :meth:`forward`: correct, but every layer runs on S x B rows. For ``"none"`` the mean is
        computed on S rows and repeated over B (z has no effect, so every ACDE is 0). Peak memory
        is about ``E * S * B * hidden_dim`` floats for the last hidden activations (plus their
        autograd copies): 40M floats for E=5, S=B=200, H=200; subsample states if that is too
        much.

        Args:
            x: ``[E, S, in_dim]`` states (with actions).
            z: ``[E, B, z_dim]`` contexts (for ``"none"`` only its shape is used, any last dim).
            members: optional ``[M]`` member indices (``"late"`` only): evaluate just those
                members, with x ``[M, S, in_dim]`` and z ``[M, B, z_dim]``; the cost falls by
                E / M. Used by the trainer to estimate the ACDE from a random member per step.

        Returns:
            ``[E, S, B, out_dim]`` (``[M, S, B, out_dim]`` with ``members``).
        """
        if members is not None:
            if self.z_injection != "late":
                raise ValueError("pairwise_mean(members=...) needs z_injection='late'")
            return self._pairwise_mean_late(x, z, members)
        self._check(x, self.in_dim, "x", "S")
        if self.z_injection == "none":
            if z.dim() != 3 or z.shape[0] != self.ensemble_size:
                raise ValueError(
                    f"z must have shape [E={self.ensemble_size}, B, *], got {tuple(z.shape)}"
                )
            mean, _ = self.forward(x)
            return mean.unsqueeze(2).expand(-1, -1, z.shape[1], -1)
        self._check(z, self.z_dim, "z", "B")
        n_members, n_states, _ = x.shape
        n_ctx = z.shape[1]

        if self.z_injection == "input":
            x_pairs = x.unsqueeze(2).expand(-1, -1, n_ctx, -1).reshape(n_members, -1, self.in_dim)
            z_pairs = z.unsqueeze(1).expand(-1, n_states, -1, -1).reshape(n_members, -1, self.z_dim)
            mean, _ = self.forward(x_pairs, z_pairs)
            return mean.reshape(n_members, n_states, n_ctx, self.out_dim)

        return self._pairwise_mean_late(x, z, None)

    def _pairwise_mean_late(self, x: Tensor, z: Tensor, members: Tensor | None) -> Tensor:
        n_members, n_states, _ = x.shape
        n_ctx = z.shape[1]
        h = x
        for layer in self.hidden_layers[:-1]:
            h = F.silu(layer(h, members))
        last = self.hidden_layers[-1]
        weight = last.weight if members is None else last.weight[members]
        bias = last.bias if members is None else last.bias[members]
        out_w = self.output_layer.weight if members is None else self.output_layer.weight[members]
        out_b = self.output_layer.bias if members is None else self.output_layer.bias[members]
        h_dim = h.shape[-1]
        # The last layer's input is [h; z], so its weight splits into the rows for h and for z.
        pre_h = torch.baddbmm(bias, h, weight[:, :h_dim])  # [E, S, H]
        pre_z = torch.bmm(z, weight[:, h_dim:])  # [E, B, H]
        act = F.silu(pre_h.unsqueeze(2) + pre_z.unsqueeze(1))  # [E, S, B, H]
        w_mean = out_w[..., : self.out_dim]
        b_mean = out_b[..., : self.out_dim]
        mean = torch.baddbmm(b_mean, act.reshape(n_members, -1, self.hidden_dim), w_mean)
        return mean.reshape(n_members, n_states, n_ctx, self.out_dim)

    def decayed_layers(self) -> list[EnsembleLinear]:
        """The hidden layers and the output layer."""
        return [*self.hidden_layers, self.output_layer]

    def extra_repr(self) -> str:
        return (
            f"in_dim={self.in_dim}, out_dim={self.out_dim}, z_dim={self.z_dim}, "
            f"z_injection={self.z_injection!r}, weight_decay={self.weight_decay}"
        )
