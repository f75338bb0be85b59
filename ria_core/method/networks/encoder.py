"""The relational context encoder g: a history of transitions -> the context vector z_hat."""

from __future__ import annotations

from collections.abc import Sequence

from torch import Tensor, nn


class ContextEncoder(nn.Module):
    """The context encoder g(tau_{t-k:t-1}; phi) of the paper (Sec. 3.3).

    An MLP on the flattened history of the ``k`` transitions before time t. Each transition is a
    feature vector of size ``feature_dim`` (in the released code: the state difference and the
    action, concatenated; zero-filled before the start of an episode; building those features is
    the data pipeline's job). Hidden layers use ReLU; the last layer is linear, so z is unbounded.

    Args:
        feature_dim: size of one transition's features.
        history_len: k, the number of past transitions (10 in the paper).
        hidden_dims: sizes of the hidden layers ((256, 128, 64) as in CaDM and RIA).
        z_dim: size of z_hat (10 in the paper).
    """

    def __init__(
        self,
        feature_dim: int,
        history_len: int = 10,
        hidden_dims: Sequence[int] = (256, 128, 64),
        z_dim: int = 10,
    ) -> None:
        super().__init__()
        if feature_dim < 1 or history_len < 1 or z_dim < 1:
            raise ValueError(
                "feature_dim, history_len and z_dim must be >= 1, got "
                f"{feature_dim}, {history_len}, {z_dim}"
            )
        self.feature_dim = feature_dim
        self.history_len = history_len
        self.z_dim = z_dim
        layers: list[nn.Module] = []
        in_dim = history_len * feature_dim
        for width in hidden_dims:
            layers += [nn.Linear(in_dim, width), nn.ReLU()]
            in_dim = width
        layers.append(nn.Linear(in_dim, z_dim))
        self.net = nn.Sequential(*layers)

    def forward(self, history: Tensor) -> Tensor:
        """Encode histories.

        Args:
            history: ``[..., k, feature_dim]``, oldest transition first (usually ``[B, k, f]``).

        Returns:
            z_hat: ``[..., z_dim]``.
        """
        expected = (self.history_len, self.feature_dim)
        if history.dim() < 2 or tuple(history.shape[-2:]) != expected:
            raise ValueError(
                f"history must have shape [..., {expected[0]}, {expected[1]}] "
                f"(history_len, feature_dim), got {tuple(history.shape)}"
            )
        return self.net(history.flatten(start_dim=-2))
